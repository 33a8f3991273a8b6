"""The peers study as one figure: mean steps to failure of every controller in every cell, on each
plant measured (``bench/peers.py``'s records in bench/results.json) -> docs/peers-mfpt.png.

    python bench/peers_figure.py

Bars are the counted mean steps to failure with their 95 % interval; a cell where no walk fell is
drawn at the interval's lower end, hatched (the true figure is larger).
"""

from __future__ import annotations

import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from common import RESULTS, ROOT  # noqa: E402

PLANTS = (("peers_fast_ideal", "ideal plant"),
          ("peers_fast_computed-torque", "compiled computed-torque plant"),
          ("peers_mujoco_computed-torque", "MuJoCo"))
#: studies of further controllers on a plant's draws (``bench/peers.py --label``), drawn beside its
#: own: the same walks, steps, seed and rows
EXTRA = {"peers_fast_computed-torque": ("peers_fast_computed-torque_hzd",),
         "peers_mujoco_computed-torque": ("peers_mujoco_computed-torque_hzd500",)}
COLOURS = {"robust": "#1f77b4", "deadbeat": "#9ecae1", "hlip": "#d62728", "capture-point": "#ff9896",
           "hzd": "#2ca02c"}


def parse(cell: str) -> tuple[float, float, float, bool]:
    """(value, low, high, censored) of a table cell: '> N' or 'M [lo, hi]'."""
    if cell.startswith(">"):
        v = float(cell[1:].replace(",", ""))
        return v, v, v, True
    m = re.match(r"([\d.e+]+) \[([\d.e+]+), ([\d.e+]+)\]", cell)
    if m is None:
        raise ValueError(f"not a mean-steps-to-failure cell: {cell!r}")
    return float(m[1]), float(m[2]), float(m[3]), False


def merged(data: dict, key: str) -> dict:
    """The record ``key`` with the controllers of its :data:`EXTRA` studies appended (each checked to
    be on the same draws)."""
    rec = dict(data[key])
    rows = [list(r) for r in rec["mean_steps_to_failure"]]
    ctrls = list(rec["controllers"])
    for extra in EXTRA.get(key, ()):
        if extra not in data:
            continue
        other = data[extra]
        same = [(rec[k], other[k]) for k in ("walks", "max_steps", "seed")]
        cells = [r[:2] for r in other["mean_steps_to_failure"]]
        if any(a != b for a, b in same) or cells != [r[:2] for r in rows]:
            raise SystemExit(f"{extra}: not on {key}'s draws (walks, max_steps, seed, rows): {same}")
        ctrls += other["controllers"]
        for r, o in zip(rows, other["mean_steps_to_failure"], strict=True):
            r += o[2:]
    rec.update(controllers=ctrls, mean_steps_to_failure=rows)
    return rec


def main() -> None:
    import json

    data = json.loads(RESULTS.read_text())
    plants = [(k, t) for k, t in PLANTS if k in data]
    fig, axes = plt.subplots(1, len(plants), figsize=(5 * len(plants), 4.2), sharey=True)
    for ax, (key, title) in zip(np.atleast_1d(axes), plants, strict=True):
        rec = merged(data, key)
        ctrls = rec["controllers"]
        rows = rec["mean_steps_to_failure"]
        width = 0.8 / len(ctrls)
        for j, c in enumerate(ctrls):
            for i, row in enumerate(rows):
                v, lo, hi, cens = parse(row[2 + j])
                x = i + (j - (len(ctrls) - 1) / 2) * width
                ax.bar(x, v, width, color=COLOURS.get(c, "grey"), hatch="//" if cens else None,
                       edgecolor="black" if cens else COLOURS.get(c, "grey"), linewidth=0.5)
                if not cens:
                    ax.plot([x, x], [lo, hi], color="black", linewidth=0.8)
        ax.set_xticks(range(len(rows)), [f"{r[0]} {r[1]}" for r in rows])
        ax.set_yscale("log")
        ax.set_title(f"{title} ({rec['walks']} x {rec['max_steps']}, seed {rec['seed']})", fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("mean steps to failure (hatched: no fall, lower bound)")
    from matplotlib.patches import Patch

    names = data[plants[0][0]]["controllers"]
    np.atleast_1d(axes)[0].legend([Patch(color=COLOURS.get(c, "grey")) for c in names], names, fontsize=8,
                                  loc="upper right")
    fig.suptitle("configs/robust.yaml's robot: the paper's controllers and the field's (docs/peers.md)")
    fig.tight_layout()
    out = ROOT / "docs" / "peers-mfpt.png"
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main()
