"""Runs brainextractor (a Python re-implementation of FSL BET, PyPI) on NIfTI
files for bench_skullstrip.py, inside the benchmark's own venv.

usage: python skullstrip_bet_worker.py REPEATS IN.nii.gz OUT_MASK.nii.gz [IN OUT ...]
Prints one JSON line per input: {"input", "seconds": [...]}. The first call
of the process also compiles brainextractor's numba kernels; that warm-up run
on the first input is timed separately as "warmup_seconds" and left out.
"""
import contextlib
import io
import json
import sys
import time
import warnings

import nibabel as nib
import numpy as np
from brainextractor import BrainExtractor


def extract(path):
    img = nib.load(path)
    # brainextractor prints every iteration; keep the benchmark's output readable.
    with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        started = time.perf_counter()
        bet = BrainExtractor(img=img)
        bet.run()
        mask = bet.compute_mask()
        seconds = time.perf_counter() - started
    return img, (mask > 0).astype(np.uint8), seconds


def main(argv):
    repeats = int(argv[0])
    pairs = list(zip(argv[1::2], argv[2::2]))
    _, _, warmup = extract(pairs[0][0])
    for source, target in pairs:
        times = []
        for _ in range(repeats):
            img, mask, seconds = extract(source)
            times.append(seconds)
        out = nib.Nifti1Image(mask, img.affine)
        out.set_qform(img.affine, code=1)
        out.set_sform(img.affine, code=1)
        out.to_filename(target)
        print(json.dumps({"input": source, "seconds": times, "warmup_seconds": warmup}), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
