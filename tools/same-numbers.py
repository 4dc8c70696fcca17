#!/usr/bin/env python3
"""Do two report trees hold the same numbers?

    tools/same-numbers.py BEFORE_DIR AFTER_DIR [--tol 1e-12]

Compares every number in the JSON outputs (fit.json, posterior.json,
compare.json, summary.json, table2_fit.json, plan outputs) and every numeric
cell of the CSV outputs (residuals.csv, plan.csv, sobol.csv, ...) of the two
trees, report by report: |a - b| <= tol * max(1, |a|, |b|). Key order, key
spelling of absent-versus-null, text formatting and changed text values
(warnings reworded) are not counted; a number present
on one side and absent on the other is a difference. Provenance records
(inputs-*.json) hold hashes and are skipped.

Used to show that a refactor of the report layer (issue 23) keeps every value:
copy `reports/` aside, change the code, run `atiim report --force`, then run this
over the copy and the new tree. Exit status 0 when every value matches, 1 otherwise.
"""
import csv
import json
import math
import sys
from pathlib import Path


def leaves(v, path=""):
    """(path, value) for every number, string and bool below v; nulls dropped."""
    if isinstance(v, dict):
        for k, x in v.items():
            yield from leaves(x, f"{path}/{k}")
    elif isinstance(v, list):
        for i, x in enumerate(v):
            yield from leaves(x, f"{path}[{i}]")
    elif v is None:
        return
    else:
        yield path, v


def csv_leaves(p):
    with open(p, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return
    head = rows[0]
    for i, row in enumerate(rows[1:]):
        for k, cell in zip(head, row):
            try:
                yield f"[{i}]/{k}", float(cell)
            except ValueError:
                yield f"[{i}]/{k}", cell


def close(a, b, tol):
    if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str) or isinstance(b, str):
        return a == b
    a, b = float(a), float(b)
    if math.isnan(a) and math.isnan(b):
        return True
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


def numbers(p):
    if p.suffix == ".json":
        return dict(leaves(json.loads(p.read_text())))
    return dict(csv_leaves(p))


def main():
    args = sys.argv[1:]
    tol = 1e-12
    if "--tol" in args:
        i = args.index("--tol")
        tol = float(args[i + 1])
        del args[i : i + 2]
    if len(args) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    before, after = Path(args[0]), Path(args[1])
    files = sorted(
        p.relative_to(before)
        for p in before.rglob("*")
        if p.suffix in (".json", ".csv") and not p.name.startswith("inputs-")
    )
    bad = 0
    compared = 0
    texts = 0
    for rel in files:
        q = after / rel
        if not q.exists():
            print(f"{rel}: missing in {after}")
            bad += 1
            continue
        a, b = numbers(before / rel), numbers(q)
        diffs = []
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                # text-only keys may be added or renamed; numbers may not go missing
                x = a.get(k, b.get(k))
                if isinstance(x, (int, float)) and not isinstance(x, bool):
                    diffs.append(f"  {k}: {a.get(k, '(absent)')} vs {b.get(k, '(absent)')}")
                continue
            if isinstance(a[k], str) or isinstance(b[k], str):
                if a[k] != b[k]:
                    texts += 1
                continue
            compared += 1
            if not close(a[k], b[k], tol):
                diffs.append(f"  {k}: {a[k]!r} vs {b[k]!r}")
        if diffs:
            bad += 1
            print(f"{rel}: {len(diffs)} difference(s)")
            for d in diffs[:20]:
                print(d)
    print(
        f"{len(files)} files, {compared} numbers compared, {bad} file(s) with numbers that differ "
        f"(tol {tol:g}); {texts} text value(s) changed (not counted)"
    )
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
