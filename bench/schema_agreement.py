"""The config schema against the loader on every scalar leaf of the paper's config, every value.

    python bench/schema_agreement.py                  # every leaf x the fixed values + 20 random each
    python bench/schema_agreement.py --random 100 --seed 3
    python bench/schema_agreement.py --random 0       # only the fixed values

The full version of tests/cli/test_config_schema.py::test_schema_and_loader_agree_on_one_field,
which draws 100 (leaf, value) pairs with hypothesis. Here each scalar leaf (SCALAR_LEAVES of that
file: the leaves whose validity depends on no other field) is replaced, one at a time, by each of
the test's FIXED_VALUES and by ``--random`` random values (floats in +-1e6, log-uniform magnitudes
1e-12..1e6 of both signs, integers in +-1e6, strings of up to 5 characters), and ``deadbeat config
schema``'s JSON Schema must accept the config exactly when the loader does. A float with an integral
value in an integer field is skipped, as in the test. Prints the pairs where they disagree (at most
``--show``), the count per leaf section, and the time per pair; exits 1 on any disagreement. Writes
the key "schema_agreement" of bench/results.json.
"""

from __future__ import annotations

import argparse
import string
import sys
import time
from collections import Counter

import numpy as np
from common import RESULTS, finish, now, print_table, start, update_results

from tests.cli.test_config_schema import FIXED_VALUES, SCALAR_LEAVES, _loads, _valid, _with, comparable


def random_values(rng: np.random.Generator, k: int) -> list:
    """``k`` values of the kinds the property test's strategy draws besides the fixed list."""
    chars = string.ascii_letters + string.digits + string.punctuation + " \u00e9\u03c0"
    out: list = []
    for i in range(k):
        kind = i % 4
        if kind == 0:
            out.append(float(rng.uniform(-1e6, 1e6)))
        elif kind == 1:
            out.append(float(rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-12, 6)))
        elif kind == 2:
            out.append(int(rng.integers(-10**6, 10**6 + 1)))
        else:
            out.append("".join(rng.choice(list(chars), size=int(rng.integers(0, 6)))))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random", type=int, default=20, help="random values per leaf besides the fixed ones")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--show", type=int, default=20, help="disagreements printed at most")
    ap.add_argument("--results", default=str(RESULTS))
    args = ap.parse_args()
    machine = start("schema_agreement.py")
    import jsonschema

    from deadbeat_cli.config.schema import config_schema

    validator = jsonschema.Draft202012Validator(config_schema())
    rng = np.random.default_rng(args.seed)
    print(f"{len(SCALAR_LEAVES)} scalar leaves x ({len(FIXED_VALUES)} fixed + {args.random} random values)",
          flush=True)
    checked, skipped, accepted = Counter(), Counter(), Counter()
    bad: list[tuple[str, object, bool, bool]] = []
    t0 = time.perf_counter()
    for path in SCALAR_LEAVES:
        section = path.split(".")[0]
        for value in [*FIXED_VALUES, *random_values(rng, args.random)]:
            if not comparable(path, value):
                skipped[section] += 1
                continue
            data = _with(path, value)
            by_schema, by_loader = _valid(validator, data), _loads(data)
            checked[section] += 1
            accepted[section] += by_loader
            if by_schema != by_loader:
                bad.append((path, value, by_schema, by_loader))
    seconds = time.perf_counter() - t0
    n = sum(checked.values())
    per_section = {s: {"checked": checked[s], "accepted_by_loader": accepted[s], "skipped": skipped[s],
                       "disagree": sum(1 for b in bad if b[0].split(".")[0] == s)} for s in sorted(checked)}
    print_table(["section", "pairs", "loader accepts", "skipped", "disagree"],
                [[s, v["checked"], v["accepted_by_loader"], v["skipped"], v["disagree"]]
                 for s, v in per_section.items()])
    print(f"{n} pairs in {seconds:.1f} s ({1e3 * seconds / max(n, 1):.1f} ms a pair); "
          f"{len(bad)} disagreements", flush=True)
    for path, value, s, ld in bad[:args.show]:
        print(f"  {path} = {value!r}: schema {'accepts' if s else 'refuses'}, loader "
              f"{'accepts' if ld else 'refuses'}")
    machine = finish(machine)
    update_results(args.results, "schema_agreement", {
        "leaves": len(SCALAR_LEAVES), "fixed_values": len(FIXED_VALUES), "random_per_leaf": args.random,
        "seed": args.seed, "pairs": n, "skipped": sum(skipped.values()), "disagreements": len(bad),
        "first_disagreements": [[p, repr(v), s, ld] for p, v, s, ld in bad[:args.show]],
        "per_section": per_section, "seconds": seconds, "machine": machine, "date": now()})
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
