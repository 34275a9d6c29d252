#!/usr/bin/env python3
"""Draw the learning curves of an update experiment (exp6): for each user, the median training
and test error per iteration k of the paper's QP, naive and each other update, with the
quartiles as bands, from the experiment's summary.json.

    python3 scripts/update_curves.py OUT/summary.json FIGURE.png [--title TEXT]

Needs matplotlib: python/.venv has it once the tests ran, so run it as
python/.venv/bin/python scripts/update_curves.py …"""

import argparse
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

UPDATES = [("qp", "paper's QP", "#1f77b4"), ("naive", "naive", "#7f7f7f"),
           ("per-direction", "per direction", "#d62728")]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("summary")
    p.add_argument("figure")
    p.add_argument("--title", default="")
    a = p.parse_args()
    try:
        with open(a.summary, encoding="utf-8") as f:
            arms = {arm["arm"]: arm for arm in json.load(f)["arms"]}
    except (OSError, ValueError, KeyError) as e:
        print(f"{a.summary}: not an experiment summary ({e})", file=sys.stderr)
        return 2
    order = ["optimal", "uniform", "mistaken"]
    users = sorted({name.split("_user=")[1] for name in arms if "_user=" in name},
                   key=lambda u: (order.index(u) if u in order else len(order), u))
    if not users:
        print(f"{a.summary}: no arms named <update>_user=<user>", file=sys.stderr)
        return 2
    fig, axes = plt.subplots(2, len(users), figsize=(4.2 * len(users), 6.4), sharex=True,
                             sharey="row", squeeze=False)
    for col, user in enumerate(users):
        for row, part in enumerate(["train", "test"]):
            ax = axes[row][col]
            for arm, label, colour in UPDATES:
                s = arms.get(f"{arm}_user={user}")
                if s is None:
                    continue
                med = s[f"{part}_curve_median"]
                q = s[f"{part}_curve_quartiles"]
                k = list(range(len(med)))
                ax.fill_between(k, [x[0] for x in q], [x[1] for x in q], color=colour,
                                alpha=0.15, linewidth=0)
                ax.plot(k, med, color=colour, label=label, linewidth=1.8)
            prior = arms.get(f"qp_user={user}")
            if prior is not None:
                ax.axhline(prior[f"{part}_curve_median"][0], color="black", linewidth=0.8,
                           linestyle=":", label="prior (k = 0)")
            ax.set_title(f"{user} user: {part}")
            ax.set_xticks(range(0, len(med), 5) if med else [])
            ax.grid(alpha=0.3)
            if row == 1:
                ax.set_xlabel("corrections so far, k")
            if col == 0:
                ax.set_ylabel("relative error (median, quartiles)")
    axes[0][0].legend(loc="upper right", fontsize=8)
    if a.title:
        fig.suptitle(a.title)
    fig.tight_layout()
    fig.savefig(a.figure, dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())
