#!/usr/bin/env python3
"""A researcher's own estimator for `longhaul study` (method "command"), standard library only.

Called as: example_estimator.py LOG OUT NAMES  ({data} {out} {estimate} in the spec). Reads the
log (CSV, '#' comments, header t,s,v,tau,theta,...) and writes OUT with the columns of
`longhaul mhe --out`: t, then each name and std_<name>. This one is the prior alone: the Table 6.1
value moved by +20 % (W: -20 %) with the deviation of the prior weight q_A = 0.5, 1/sqrt(0.5).
"""
import csv
import sys

TABLE_6_1 = {"C_roll": 4.8e-3, "CdAf": 0.53 * 9.0, "W": 5.0}
log, out, names = sys.argv[1], sys.argv[2], sys.argv[3].split(",")
with open(log) as f:
    rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
with open(out, "w") as f:
    f.write(",".join(["t"] + [c for n in names for c in (n, "std_" + n)]) + "\n")
    for row in rows[1:]:
        values = [row["t"]]
        for n in names:
            values += [repr(TABLE_6_1[n] * (0.8 if n == "W" else 1.2)), repr(0.5 ** -0.5)]
        f.write(",".join(values) + "\n")
