#!/usr/bin/env python3
"""A researcher's own estimator, usable in process and as a `command` (docs/formats.md).

Least squares on the force balance (2.4) summed over non-overlapping windows of L samples, with W
known (the truck's): over the window k (samples j = kL .. (k+1)L),

    sum_j (tau_j / r - m g sin theta_j) dt - M (v_(k+1)L - v_kL)
        = C_roll * sum_j m g cos theta_j dt + CdAf * sum_j 0.5 rho_a (v_j - W)^2 dt + e_k,

with M = m + J_wheel / r^2 and e_k dominated by the speed noise: var e_k = 2 (M sigma_v)^2 +
L (dt sigma_tau / r)^2. Neighbouring windows share no sample, so the e_k are independent and the
recursive (cumulative) solution with the prior N(init, 1/q_A) gives the posterior mean and its
full covariance after every window. Vectorized with NumPy: no loop over the rows.

In process:  longhaul.study(spec, estimators={"wls": window_least_squares})
As a command: ["window_least_squares.py", "{data}", "{out}", "{estimate}", "{init}", "{truck}",
               "{sigma}", "{seed}"]
"""
import sys

import numpy as np

WINDOW = 50          # L: samples per regression row (5 s at dt = 0.1 s)
PRIOR_WEIGHT = 0.5   # q_A, as the built-in estimators' default (Table 6.2)


def window_least_squares(log, estimate, init, truck, sigma, seed=None):
    """Returns {t, estimates (K, n), covariance (K, n, n)} for n = len(estimate) of C_roll, CdAf."""
    names = list(estimate)
    for name in names:
        if name not in ("C_roll", "CdAf"):
            raise ValueError("window_least_squares estimates C_roll and CdAf only, not " + name)
    t = np.asarray(log["t"], dtype=float)
    v = np.asarray(log["v"], dtype=float)
    tau = np.asarray(log["tau"], dtype=float)
    theta = np.asarray(log["theta"], dtype=float)
    dt = t[1] - t[0]
    m, g, r, rho, wind = truck.m, truck.g, truck.r_wheel, truck.rho_a, truck.W
    mass = m + truck.J_wheel / r**2
    windows = (len(t) - 1) // WINDOW
    if windows < 1:
        raise ValueError("the log is shorter than one window of %d samples" % WINDOW)
    n = windows * WINDOW
    shape = (windows, WINDOW)
    drive = ((tau[:n] / r - m * g * np.sin(theta[:n])) * dt).reshape(shape).sum(axis=1)
    y = drive - mass * (v[WINDOW:n + 1:WINDOW] - v[0:n:WINDOW])
    regressors = {
        "C_roll": (m * g * np.cos(theta[:n]) * dt).reshape(shape).sum(axis=1),
        "CdAf": (0.5 * rho * (v[:n] - wind) ** 2 * dt).reshape(shape).sum(axis=1),
    }
    fixed = {"C_roll": truck.C_roll, "CdAf": truck.CdAf}
    for name in fixed:  # the parameters not estimated move to the left-hand side
        if name not in names:
            y = y - fixed[name] * regressors[name]
    phi = np.stack([regressors[name] for name in names], axis=1)            # (K, n)
    variance = 2.0 * (mass * sigma["v"]) ** 2 + WINDOW * (dt * sigma["tau"] / r) ** 2
    prior = np.array([init[name] for name in names])
    information = np.cumsum(phi[:, :, None] * phi[:, None, :], axis=0) / variance
    information += PRIOR_WEIGHT * np.eye(len(names))
    vector = np.cumsum(phi * y[:, None], axis=0) / variance + PRIOR_WEIGHT * prior
    covariance = np.linalg.inv(information)
    estimates = np.einsum("kab,kb->ka", covariance, vector)
    return {"t": t[WINDOW:n + 1:WINDOW], "estimates": estimates, "covariance": covariance}


def main(argv):
    """DATA OUT NAMES INIT TRUCK SIGMA SEED, as {data} {out} {estimate} {init} {truck} {sigma}
    {seed} give them; writes t, each name, std_<name> and cov_<a>_<b> (a <= b)."""
    import longhaul

    data, out, names, init, truck, sigma = argv[1:7]
    pairs = lambda text: {k: float(v) for k, v in (item.split("=") for item in text.split(","))}
    log = longhaul.read_log(data)
    names = names.split(",")
    result = window_least_squares(log.to_dict(), names, pairs(init), longhaul.read_truck(truck),
                                  pairs(sigma))
    columns = ["t"] + [c for name in names for c in (name, "std_" + name)]
    columns += ["cov_%s_%s" % (names[a], names[b]) for a in range(len(names))
                for b in range(a, len(names))]
    with open(out, "w") as f:
        f.write(",".join(columns) + "\n")
        for k, t in enumerate(result["t"]):
            p = result["covariance"][k]
            row = [t] + [x for j in range(len(names))
                         for x in (result["estimates"][k, j], np.sqrt(p[j, j]))]
            row += [p[a, b] for a in range(len(names)) for b in range(a, len(names))]
            f.write(",".join(repr(float(x)) for x in row) + "\n")


if __name__ == "__main__":
    main(sys.argv)
