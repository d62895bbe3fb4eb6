#!/usr/bin/env python3
"""Fits the confidence model of lib/reconstruction/confidence.h on evaluated batches.

Usage: fit_confidence.py --model OUT.json --samples OUT.csv [--previous MODEL.json] RUN...
Each RUN is a folder with out/ (a reconstruct.mk batch) and evaluation.json (evaluate
--write-json of it against synth-scene's ground truth). For every evaluated object, its
confidence_figures (result.json) and its relative RMSE are one sample; the model is an
L2-regularised logistic regression of P(rmse <= 2% of the diagonal) on the standardised
figures, solved by Newton's method (pure Python: no numpy on every machine). The verdict
threshold is the confidence below which QUANTILE of the calibration objects over 2% fall.
Standard library only.
"""
import argparse
import csv
import json
import math
import os
import sys

BAD_PERCENT = 2.0  # what the confidence is the probability of not exceeding
GOOD_PERCENT = 1.0


def samples_of(run):
    evaluation = json.load(open(os.path.join(run, "evaluation.json")))
    out = []
    for o in evaluation["objects"]:
        result = json.load(open(os.path.join(run, "out", o["image"], "result.json")))
        obj = next(x for x in result["objects"] if x["name"] == o["name"])
        if "confidence_figures" not in obj:
            sys.exit(f"{run}/out/{o['image']}/result.json: object {o['name']} has no "
                     "confidence_figures (reconstructed by an older reconstruct?)")
        out.append({"run": os.path.basename(os.path.normpath(run)), "image": o["image"],
                    "name": o["name"], "rmse_percent": o["rmse_percent"],
                    **obj["confidence_figures"]})
    return out


def solve(a, b):
    """Gauss-Jordan with partial pivoting: a x = b (a is small and positive definite)."""
    n = len(b)
    m = [row[:] + [b[i]] for i, row in enumerate(a)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(m[r][c]))
        m[c], m[p] = m[p], m[c]
        for r in range(n):
            if r != c and m[r][c] != 0:
                f = m[r][c] / m[c][c]
                m[r] = [x - f * y for x, y in zip(m[r], m[c])]
    return [m[i][n] / m[i][i] for i in range(n)]


def fit_logistic(x, y, l2):
    """Weights w (bias last) maximising sum log p(y|x) - l2/2 |w without bias|^2."""
    n = len(x[0]) + 1
    w = [0.0] * n
    rows = [xi + [1.0] for xi in x]
    for _ in range(50):
        grad = [0.0] * n
        hess = [[0.0] * n for _ in range(n)]
        for xi, yi in zip(rows, y):
            z = sum(a * b for a, b in zip(w, xi))
            p = 1 / (1 + math.exp(-max(-30, min(30, z))))
            for j in range(n):
                grad[j] += (yi - p) * xi[j]
                for k in range(n):
                    hess[j][k] += p * (1 - p) * xi[j] * xi[k]
        for j in range(n - 1):
            grad[j] -= l2 * w[j]
            hess[j][j] += l2
        step = solve(hess, grad)
        w = [a + b for a, b in zip(w, step)]
        if max(abs(s) for s in step) < 1e-8:
            break
    return w


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True, help="write the fitted model here (JSON)")
    ap.add_argument("--samples", required=True, help="write the calibration samples here (CSV)")
    ap.add_argument("--previous", help="model JSON whose vertex scale is kept")
    ap.add_argument("--quantile", type=float, default=0.95,
                    help="share of the objects over 2%% the threshold marks doubtful")
    ap.add_argument("--l2", type=float, default=1.0, help="ridge penalty on the weights")
    ap.add_argument("--note", default="", help="what the runs were (kept in provenance)")
    ap.add_argument("runs", nargs="+")
    a = ap.parse_args()
    previous = json.load(open(a.previous)) if a.previous else {}
    samples = [s for run in a.runs for s in samples_of(run)]
    # Every figure reconstruct wrote, in its order.
    features = [k for k in samples[0] if k not in ("run", "image", "name", "rmse_percent")]
    if len(samples) < 2 * len(features):
        sys.exit(f"fit_confidence: {len(samples)} samples for {len(features)} figures: too few")
    with open(a.samples, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["run", "image", "name", "rmse_percent"] + features,
                           extrasaction="ignore")
        w.writeheader()
        w.writerows(samples)
    columns = [[s[k] for s in samples] for k in features]
    mean = [sum(c) / len(c) for c in columns]
    scale = [max(1e-6, math.sqrt(sum((v - m) ** 2 for v in c) / len(c)))
             for c, m in zip(columns, mean)]
    x = [[(s[k] - m) / d for k, m, d in zip(features, mean, scale)] for s in samples]
    y = [1.0 if s["rmse_percent"] <= BAD_PERCENT else 0.0 for s in samples]
    if not 0 < sum(y) < len(y):
        sys.exit("fit_confidence: every sample is on one side of 2%: nothing to tell apart")
    w = fit_logistic(x, y, a.l2)
    conf = [1 / (1 + math.exp(-(sum(a_ * b for a_, b in zip(w, xi)) + w[-1]))) for xi in x]
    bad = sorted(c for c, s in zip(conf, samples) if s["rmse_percent"] > BAD_PERCENT)
    # The smallest threshold that puts the quantile of the bad ones below it.
    k = min(len(bad) - 1, math.ceil(a.quantile * len(bad)) - 1)
    threshold = min(0.99, bad[k] + 1e-6) if bad else 0.5
    good = [c for c, s in zip(conf, samples) if s["rmse_percent"] < GOOD_PERCENT]
    good_doubtful = sum(c < threshold for c in good)
    bad_doubtful = sum(c < threshold for c in bad)
    model = {
        "features": features, "mean": mean, "scale": scale, "weights": w[:-1], "bias": w[-1],
        "doubtful_below": threshold,
        "vertex_distance_scale": previous.get("vertex_distance_scale", 10),
        "provenance": {"command": "make calibrate-confidence (bench/calibrate_confidence.sh)",
                       "runs": [os.path.basename(os.path.normpath(r)) for r in a.runs],
                       "note": a.note, "samples": len(samples),
                       "over_2_percent": len(bad), "under_1_percent": len(good),
                       "calibration_over_2_percent_doubtful": bad_doubtful,
                       "calibration_under_1_percent_doubtful": good_doubtful,
                       "quantile": a.quantile, "l2": a.l2}}
    with open(a.model + ".tmp", "w") as f:
        json.dump(model, f, indent=1)
        f.write("\n")
    os.replace(a.model + ".tmp", a.model)
    print(f"fit_confidence: {len(samples)} objects ({len(bad)} over 2%, {len(good)} under 1%); "
          f"doubtful below {threshold:.3f}: {bad_doubtful}/{len(bad)} over 2%, "
          f"{good_doubtful}/{len(good)} under 1% (on the calibration set itself)")
    for name, weight in sorted(zip(features, w), key=lambda t: -abs(t[1])):
        print(f"  {name:24s} {weight:+.3f}")


if __name__ == "__main__":
    main()
