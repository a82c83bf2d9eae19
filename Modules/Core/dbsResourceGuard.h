// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @file    dbsResourceGuard.h
 * @brief   Checks made before a large allocation: overflow-checked sizes,
 *          the file's own length, the process's memory limit. Shared by the
 *          readers (DBS::IO), the mesher, the field solver and the renderer.
 *
 * A reader computes what a header promises with CheckedMultiply (every
 * 64-bit count is checked before it is multiplied), compares it with what the
 * file can hold (FileLength), and asks CheckAllocation before it allocates:
 * that refuses a size above the memory this process may still use, which is
 * the smaller of RLIMIT_AS (less the address space already mapped) and the
 * cgroup memory limit (v2 `memory.max` less `memory.current`, or v1
 * `memory.limit_in_bytes` less `memory.usage_in_bytes`); the machine's free
 * memory plays no part. Messages carry the numbers in bytes.
 *
 * IsRegularFile names what a path is when it is not a plain file (a FIFO
 * would block a reader forever; a folder cannot be read).
 */
#ifndef dbsResourceGuard_h
#define dbsResourceGuard_h

#include "vtkDBSCoreModule.h" // for export macro

#include <cstdint>
#include <string>

namespace dbs
{
/// a * b in `product`; false (product untouched) when it overflows 64 bits.
VTKDBSCORE_EXPORT bool CheckedMultiply(std::uint64_t a, std::uint64_t b, std::uint64_t& product);

/// The product of `count` factors, false on overflow.
VTKDBSCORE_EXPORT bool CheckedProduct(const std::uint64_t* factors, int count, std::uint64_t& product);

/// The memory this process may still allocate, in bytes, and which limit sets
/// it ("RLIMIT_AS", "cgroup memory.max", ...; "none" when neither is set, then
/// the value is UINT64_MAX).
VTKDBSCORE_EXPORT std::uint64_t AvailableMemory(std::string* source = nullptr);

/// True when `bytes` (for `what`, e.g. "the voxels of 'a.nii'") may be
/// allocated; else false with a message naming both numbers and the limit.
VTKDBSCORE_EXPORT bool CheckAllocation(std::uint64_t bytes, const std::string& what, std::string& error);

/// True for a plain file (after symbolic links); else false and `error` says
/// what it is: missing, a folder, a FIFO (named pipe), a device, a socket.
VTKDBSCORE_EXPORT bool IsRegularFile(const std::string& path, std::string& error);

/// Length in bytes of a plain file; false when it cannot be determined.
VTKDBSCORE_EXPORT bool FileLength(const std::string& path, std::uint64_t& length);
} // namespace dbs

#endif
