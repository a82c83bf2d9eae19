// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @file    dbsResourceGuard.h
 * @brief   Checks a reader makes before it allocates: overflow-checked sizes,
 *          the file's own length, the process's memory limit. Private to DBS::IO.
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

#include <cstdint>
#include <string>

namespace dbs
{
/// a * b in `product`; false (product untouched) when it overflows 64 bits.
bool CheckedMultiply(std::uint64_t a, std::uint64_t b, std::uint64_t& product);

/// The product of `count` factors, false on overflow.
bool CheckedProduct(const std::uint64_t* factors, int count, std::uint64_t& product);

/// The memory this process may still allocate, in bytes, and which limit sets
/// it ("RLIMIT_AS", "cgroup memory.max", ...; "none" when neither is set, then
/// the value is UINT64_MAX).
std::uint64_t AvailableMemory(std::string* source = nullptr);

/// True when `bytes` (for `what`, e.g. "the voxels of 'a.nii'") may be
/// allocated; else false with a message naming both numbers and the limit.
bool CheckAllocation(std::uint64_t bytes, const std::string& what, std::string& error);

/// True for a plain file (after symbolic links); else false and `error` says
/// what it is: missing, a folder, a FIFO (named pipe), a device, a socket.
bool IsRegularFile(const std::string& path, std::string& error);

/// Length in bytes of a plain file; false when it cannot be determined.
bool FileLength(const std::string& path, std::uint64_t& length);
} // namespace dbs

#endif
