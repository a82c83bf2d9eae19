# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""A bounded mutation fuzzer for the case parser (dbsplan.case.load_case and
Plan.check, the whole of `dbsplan validate`), issue 18.

atheris (libFuzzer for Python) is not a Debian package; this is a plain
fixed-seed mutator instead: each input is a seed case (corpus/case/*.json,
Resources/Cases/*.json) changed by 1-4 mutations, structural (a value
replaced by another JSON type, NaN, a huge or 5000-digit number, a deep
nesting, a '..' or path-separator string, a key removed, duplicated or
added) or textual (bytes inserted, deleted, flipped, duplicate keys). The
parser may accept or refuse an input; a refusal must be a DBSPlanError
(one line, exit code 2 on the command line). Any other exception is a
finding: the input is saved under --artifacts and the run fails.

    ./dbsplan python Testing/Fuzz/fuzz_case.py [--seconds 60] [--seed 18]
Prints 'fuzz case executions N seconds S findings F'.
"""
import argparse
import copy
import json
import random
import sys
import tempfile
import time
import traceback
from pathlib import Path

from dbsplan.case import load_case
from dbsplan.errors import DBSPlanError
from dbsplan.pipeline import Plan

HERE = Path(__file__).resolve().parent

STRANGE_VALUES = [
    None, True, False, 0, -1, 1, 2 ** 31, 2 ** 63, -2 ** 63, 1e308, -1e308, 1e-320, 0.5,
    float("nan"), float("inf"), "", ".", "..", "../x.nii", "/etc/passwd", "a/b", "\u0000",
    "x" * 300, [], {}, [[]], [0, 0, 0], [1e9, 1e9, 1e9], [0, 0], [64, 64], [5000, 5000],
    "mri.nii.gz", "cathode", "anode", "off", "mA", "V", "split", "aos",
]


def seeds():
    texts = []
    for folder in (HERE / "corpus" / "case", HERE.parent.parent / "Resources" / "Cases"):
        texts += [p.read_text(encoding="utf-8") for p in sorted(folder.glob("*.json"))]
    return texts


def paths(value, prefix=()):
    """Every (path, value) inside a JSON value."""
    yield prefix, value
    if isinstance(value, dict):
        for k, v in value.items():
            yield from paths(v, prefix + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from paths(v, prefix + (i,))


def set_at(root, path, value):
    if not path:
        return value
    node = root
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    return root


def mutate_structure(rng, data):
    data = copy.deepcopy(data)
    where = rng.choice(list(paths(data)))
    path, value = where
    kind = rng.randrange(6)
    if kind == 0:
        return set_at(data, path, rng.choice(STRANGE_VALUES))
    if kind == 1 and isinstance(value, (int, float)) and not isinstance(value, bool):
        return set_at(data, path, value * rng.choice([-1, 0, 1e-12, 1e12, 10, 0.1]))
    if kind == 2 and isinstance(value, dict) and value:
        del value[rng.choice(list(value))]
        return data
    if kind == 3 and isinstance(value, dict):
        value[rng.choice(["x", "name", "unit", "size", "filter", "index"])] = \
            rng.choice(STRANGE_VALUES)
        return data
    if kind == 4 and isinstance(value, list) and value:
        if rng.random() < 0.5:
            value.append(copy.deepcopy(rng.choice(value)))
        else:
            value.pop(rng.randrange(len(value)))
        return data
    nested = rng.choice(STRANGE_VALUES)
    for _ in range(rng.choice([2, 10, 50])):
        nested = [nested] if rng.random() < 0.5 else {"k": nested}
    return set_at(data, path, nested)


def mutate_text(rng, text):
    kind = rng.randrange(5)
    if not text:
        return "{"
    i = rng.randrange(len(text))
    if kind == 0:
        return text[:i] + text[i + 1:]
    if kind == 1:
        return text[:i] + rng.choice('{}[]",:0-e.\\ntruefalsenullNaN') + text[i:]
    if kind == 2:
        return text[:i] + chr(rng.randrange(1, 0x3000)) + text[i + 1:]
    if kind == 3:
        return text[:i] + "9" * rng.choice([20, 400, 5000]) + text[i:]
    j = text.find('"', i)
    if j > 0:  # duplicate a key
        return text[:j] + '"name": "dup", ' + text[j:] if text[j - 1] in "{, \n" else text
    return "[" * 3000 + text


def one_input(rng, seed_texts):
    text = rng.choice(seed_texts)
    try:
        data = json.loads(text)
    except ValueError:
        data = None
    for _ in range(rng.randint(1, 4)):
        if data is not None and rng.random() < 0.7:
            data = mutate_structure(rng, data)
            text = json.dumps(data, allow_nan=True)
        else:
            text = mutate_text(rng, text)
            data = None
    return text


def check(path: Path):
    """What `dbsplan validate` does; a DBSPlanError is an accepted refusal."""
    try:
        case = load_case(path)
        Plan(case, path.parent / "out", show_progress=False).check()
    except DBSPlanError as error:
        message = str(error)
        if "\n" in message or not message.strip():
            raise AssertionError(f"a refusal that is not one line: {message!r}") from None


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--runs", type=int, default=0, help="stop after N inputs (0: time only)")
    parser.add_argument("--seed", type=int, default=18)
    parser.add_argument("--artifacts", type=Path, default=Path("build-fuzz/artifacts"))
    args = parser.parse_args(argv)
    rng = random.Random(args.seed)
    seed_texts = seeds()
    findings = 0
    runs = 0
    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="dbsfuzz-case-") as folder:
        path = Path(folder) / "case.json"
        while time.monotonic() - started < args.seconds and (args.runs == 0 or runs < args.runs):
            text = one_input(rng, seed_texts)
            path.write_text(text, encoding="utf-8", errors="surrogatepass")
            runs += 1
            try:
                check(path)
            except Exception:  # noqa: BLE001 - every other exception is the finding
                findings += 1
                args.artifacts.mkdir(parents=True, exist_ok=True)
                saved = args.artifacts / f"case-finding-{findings}.json"
                saved.write_text(text, encoding="utf-8", errors="surrogatepass")
                kind = traceback.format_exc().strip().splitlines()[-1]
                print(f"fuzz case: finding {findings} ({saved}): {kind[:300]}", file=sys.stderr)
                if findings >= 10:
                    break
    seconds = time.monotonic() - started
    print(f"fuzz case executions {runs} seconds {seconds:.0f} findings {findings}")
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
