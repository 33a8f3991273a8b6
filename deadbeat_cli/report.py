"""``report.md``: every figure of a pipeline run and the reproduction table, paper beside ours."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .io.atomic import write_text_atomic
from .sim.plant import PINNED

#: the paper's published numbers (section 4)
PAPER = {
    "mid_stance_speed": -1.0928, "speed": 1.27, "step_time": 0.58, "step_length": 0.73,
    "eigenvalue": 0.75, "valid": 242, "n": 891, "affine_within_10pct": 0.87,
    "affine_within_20pct": 0.98, "gp_within_2pct": 1.00,
}


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def _img(out: Path, name: str) -> str:
    return f"![{name}]({name})\n" if (out / name).exists() else ""


def reproduction_rows(summary: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """(quantity, paper, ours, difference) rows from a pipeline summary."""
    st = summary["stages"]
    rows: list[tuple[str, str, str, str]] = []
    g = st.get("gait", {})
    if "mid_stance_speed" in g:
        ev = g["eigenvalues"][0]
        ev = abs(complex(*ev)) if isinstance(ev, list) else abs(ev)
        for key, name, fmt in (("mid_stance_speed", "mid-stance speed (rad/s)", "{:.4f}"),
                               ("speed", "speed (m/s)", "{:.3f}"), ("step_time", "step time (s)",
                                                                    "{:.3f}"),
                               ("step_length", "step length (m)", "{:.3f}")):
            ours, paper = g[key], PAPER[key]
            rows.append((name, fmt.format(paper), fmt.format(ours),
                         f"{100 * (ours - paper) / abs(paper):+.1f} %"))
        rows.append(("non-zero eigenvalue", "0.75", f"{ev:.3f}",
                     f"{100 * (ev - 0.75) / 0.75:+.1f} %"))
    s = st.get("sample", {})
    if "valid" in s and s.get("design", "grid") == "grid" and s.get("n") == PAPER["n"]:
        rows.append(("valid steps on the 891 grid", "242", str(s["valid"]), f"{s['valid'] - 242:+d}"))
    elif "valid" in s:  # another design: the paper's count does not compare
        rows.append((f"valid steps of {s.get('n', '?')} ({s.get('design', '?')})", "242 of 891",
                     str(s["valid"]), ""))
    f = st.get("fit", {})
    if "affine" in f:
        a, ag = f["affine"], f["affine_gp"]
        rows += [("affine: test points within 10 %", "87 %", _pct(a["within_10pct"]),
                  f"{100 * (a['within_10pct'] - 0.87):+.1f} pt"),
                 ("affine: test points within 20 %", "98 %", _pct(a["within_20pct"]),
                  f"{100 * (a['within_20pct'] - 0.98):+.1f} pt"),
                 ("affine + GP: test points within 2 %", "100 %", _pct(ag["within_2pct"]),
                  f"{100 * (ag['within_2pct'] - 1.0):+.1f} pt")]
    all_sc = st.get("scenarios", {}).get("scenarios", {})
    sc = {n: r for n, r in all_sc.items() if "error" not in r}
    for name, paper in (("perturbation", "one step"), ("tracking", "negligible"),
                        ("stepping-stones", "zero"), ("stairs", "not in the paper"),
                        ("rough", "not in the paper")):
        if name in sc:
            r = sc[name]
            ours = f"{100 * r['max_rel_error']:.3f} % max error" + (" (FAILED)" if r["failed"] else "")
            rows.append((f"{name}: deadbeat error", paper, ours, ""))
        elif name in all_sc:
            rows.append((f"{name}: deadbeat error", paper, "not run: " + all_sc[name]["error"], ""))
    its = [sc[n]["max_iterations"] for n in sc]
    if its:
        mean = sum(sc[n]["mean_iterations"] * sc[n]["steps"] for n in sc) / sum(sc[n]["steps"] for n in sc)
        rows.append(("refinement iterations", "2 to 9", f"mean {mean:.1f}, max {max(its)}", ""))
    if not summary.get("paper_robot", True):  # another robot: the paper's numbers are context only
        rows = [(a, b, c, "") for a, b, c, _ in rows]
    return rows


def _section(title: str, body: list[str]) -> list[str]:
    """A heading with what is under it, or nothing at all when nothing is."""
    body = [b for b in body if b]
    return ["", title, "", *body] if body else []


def write_report(out: str | Path, summary: dict[str, Any], *, plots: bool = True) -> Path:
    """Write ``OUT/report.md``. ``plots=False`` (``--no-plots``): no figures, said once."""
    out = Path(out)

    def took(v: dict[str, Any]) -> str:
        return "skipped, up to date" if v.get("skipped") else f"{v.get('stage_seconds', 0):.0f} s"

    def img(name: str) -> str:
        return _img(out, name) if plots else ""

    lines = ["# deadbeat: pipeline report", "",
             f"Total time {summary.get('seconds', 0):.0f} s. Stages: "
             + ", ".join(f"{k} ({took(v)})" for k, v in summary["stages"].items()), ""]
    p = summary.get("plant")
    if p:  # which plant every number below came from
        lines += [f"Every number here was simulated on the **{p['name']}** plant, {p['hardware']}"
                  f"{_floor(p)}.", ""]
    if not plots:
        lines += ["Plots were not drawn (`--no-plots`): this report holds the numbers only.", ""]
    lines += ["## Reproduction" if summary.get("paper_robot", True) else
              "## Results (another robot than the paper's: its numbers are beside the paper's robot's, "
              "not a reproduction)", "",
              "| quantity | paper | ours | difference |", "|---|---|---|---|"]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in reproduction_rows(summary)]
    s = summary["stages"].get("sample", {})
    sampled = ("" if "failed_by_reason" not in s else f"{s['valid']} valid of {s['n']}; failed by reason: "
               + ", ".join(f"{k} {v}" for k, v in s["failed_by_reason"].items() if v) + "\n")
    lines += _section("## Sampling", [sampled, img("samples-valid.png"), img("samples-next-speed.png")])
    g = summary["stages"].get("gait", {})
    torques = ("" if not g.get("peak_torque") else  # what the actuators must give over the gait's step
               "Peak joint torques over the gait's step (N m): stance hip / swing hip / stance "
               "knee / swing knee " + " / ".join(f"{x:.1f}" for x in g["peak_torque"])
               + f"; the joints' net work {g['joint_work']:.2f} J per step.\n")
    lines += _section("## Gait", [torques, img("gait-joints.png"), img("gait-strip.png"), img("gait.gif")])
    lines += _section("## Fit", [img("fit-parity.png"), img("fit-residuals.png")])
    scenarios: list[str] = []
    for name in ("perturbation", "tracking", "stepping-stones", "stairs", "rough"):  # those run
        scenarios += _section(f"### {name}", [img(f"scenario-{name}/figure.png"),
                                              img(f"scenario-{name}/walk.gif")])
    lines += _section("## Scenarios", scenarios)
    return write_text_atomic(out / "report.md", "\n".join(lines) + "\n" + robustness_section(out))


ROBUSTNESS_MARK = "<!-- deadbeat robustness -->"


def robustness_section(out: Path) -> str:
    """The robustness study's table for ``OUT/report.md`` ('' if ``OUT/robustness`` has no summary)."""
    import json

    path = Path(out) / "robustness" / "summary.json"
    try:
        summary = json.loads(path.read_text())
    except (OSError, ValueError):
        return ""
    ctrls = list(summary["controllers"])
    lines = ["", ROBUSTNESS_MARK, "## Robustness", "",
             f"Mean steps to failure [95 % interval], {summary['walks']} walks of at most "
             f"{summary['max_steps']} steps per cell{_walked_on(summary)} (`deadbeat robustness`; the "
             "whole study with errors, energy and basins: [robustness/report.md](robustness/report.md)).",
             "",
             "| disturbance | magnitude | " + " | ".join(ctrls) + " |", "|---|---|" + "---|" * len(ctrls)]
    lines += ["| " + " | ".join(r) + " |" for r in robustness_rows(summary)]
    lines += robustness_footnotes(summary)
    return "\n".join(lines + ["", _img(Path(out), "robustness/mfpt.png")])


def _floor(plant: dict[str, Any]) -> str:
    """The floor a summary's plant stood on, as a clause (none for the paper's pinned foot)."""
    floor = plant.get("floor")
    return "" if floor in (None, PINNED) else f", on {floor}"


def _walked_on(summary: dict[str, Any]) -> str:
    """' on the MuJoCo, computed-torque plant': where the study's numbers were walked ('' for a
    summary written before the study named its plant)."""
    p = summary.get("plant")
    if not p:
        return ""
    hw = p.get("hardware", "ideal sensing and actuation")
    hardware = "" if hw.startswith("ideal") else f" (hardware: {hw})"
    return f" on the **{p['name']}** plant{hardware}{_floor(p)}"


def _push_model(summary: dict[str, Any], disturbance: str) -> str:
    """', as a force pulse of 1 ms on the torso': how the plant took a push ('' elsewhere)."""
    push = (summary.get("plant") or {}).get("push")
    return f", {push}" if disturbance == "push" and push else ""


def update_robustness_section(out: str | Path) -> Path | None:
    """Put the robustness table into an existing ``OUT/report.md`` (replacing an earlier one)."""
    report = Path(out) / "report.md"
    if not report.is_file():
        return None
    text = report.read_text()
    head = text.split("\n" + ROBUSTNESS_MARK)[0].rstrip("\n") + "\n"
    return write_text_atomic(report, head + robustness_section(Path(out)))


def _steps(x: float | None) -> str:
    return "inf" if x is None else f"{x:.0f}" if x >= 10 else f"{x:.1f}"


#: marks a censored cell whose Markov-chain estimate is infinite (one footnote says what it means)
NO_PATH_MARK = "†"


def _no_path(row: dict[str, Any]) -> bool:
    return row["falls"] == 0 and bool(row.get("markov")) and row.get("markov_mfpt") is None


def _mfpt_cell(row: dict[str, Any]) -> str:
    """'98 [57, 184]' (counted, 95 % interval); when no walk fell '> 668', with the Markov-chain
    estimate where it is finite ('> 668 (Markov 2.1e4)') or the footnote's mark where it is not."""
    lo, hi = row["ci95"]
    if row["falls"] == 0:
        m = row.get("markov_mfpt")
        markov = ("" if not row.get("markov") else f" (Markov {m:.3g})" if m is not None
                  else f" {NO_PATH_MARK}")
        return f"> {_steps(lo)}{markov}"
    return f"{_steps(row['mean_steps_to_failure'])} [{_steps(lo)}, {_steps(hi)}]"


def robustness_footnotes(summary: dict[str, Any]) -> list[str]:
    """What the table's censored cells mean, said once under it (nothing if no cell is censored)."""
    cells = [summary["controllers"][c][d][i] for c in summary["controllers"]
             for d, mags in summary["magnitudes"].items() for i in range(len(mags))]
    notes = []
    if any(r["falls"] == 0 for r in cells):
        notes.append("'> N': no walk fell; N is the lower end of the 95 % interval on the mean steps to "
                     "failure from the steps walked.")
    for c, entry in summary["controllers"].items():
        if "walked_on" in entry:
            notes.append(f"{c} walked its own plant ({entry['walked_on']}), about its own orbit, not the "
                         "config's plant and gait.")
    if any(_no_path(r) for r in cells):
        notes.append(f"{NO_PATH_MARK} The Markov-chain estimate (Byl & Tedrake 2009) is infinite: no "
                     "sampled path from the gait leads to a fall.")
    return ["", *notes] if notes else []


def robustness_rows(summary: dict[str, Any]) -> list[list[str]]:
    """One row per (disturbance, magnitude): the mean steps to failure of each controller."""
    ctrls = list(summary["controllers"])
    rows = []
    for d, mags in summary["magnitudes"].items():
        for i, m in enumerate(mags):
            rows.append([d, f"{m:g}"] + [_mfpt_cell(summary["controllers"][c][d][i]) for c in ctrls])
    return rows


def robustness_markdown(summary: dict[str, Any], *, plots: bool = True) -> str:
    """``robustness/report.md``: mean steps to failure per controller and disturbance, errors, basins;
    ``plots=False``: without the figures' links."""
    ctrls = list(summary["controllers"])
    head = "| disturbance | magnitude | " + " | ".join(ctrls) + " |"
    sep = "|---|---|" + "---|" * len(ctrls)
    u = summary["units"]
    lines = ["# deadbeat: robustness", "",
             f"Walks of at most {summary['max_steps']} steps{_walked_on(summary)} from its periodic "
             f"gait ({summary['reference_speed']:.4f} rad/s), {summary['walks']} per cell, the same "
             "disturbance sequence for every controller. Mean steps to failure (counted: steps walked "
             "/ falls, exact Poisson 95 % interval); '> N' when no walk fell, with the Markov-chain "
             "estimate (Byl & Tedrake 2009) where the disturbance allows one.", "",
             "Magnitudes: " + "; ".join(f"{d} {u[d]}" + _push_model(summary, d) for d in u
                                        if any(k.startswith(d) for k in summary["magnitudes"])) + ".",
             "",
             "## Mean steps to failure", "", head, sep]
    lines += ["| " + " | ".join(r) + " |" for r in robustness_rows(summary)]
    lines += robustness_footnotes(summary)
    def table(title: str, cell) -> None:
        lines.extend(["", title, "", head, sep])
        for d, mags in summary["magnitudes"].items():
            for i, m in enumerate(mags):
                cells = [cell(summary["controllers"][c][d][i]) for c in ctrls]
                lines.append(f"| {d} | {m:g} | " + " | ".join(cells) + " |")

    table("## RMS next-speed error (% of the gait speed)",
          lambda r: "-" if r["rms_error_pct"] is None else f"{r['rms_error_pct']:.1f}")
    g = summary["gait"]
    table(f"## Energy per step (J) and cost of transport (the gait: {g['energy_per_step']:.0f} J, "
          f"{g['cost_of_transport']:.3f})",
          lambda r: "-" if r["energy_per_step"] is None else
          f"{r['energy_per_step']:.0f} J, {r['cost_of_transport']:.3f}")
    lines.append("")
    lines.append("Energy per step: the four joints' positive work plus the push-off impulse's work, "
                 "over the steps that did not fall; cost of transport: that energy over weight times "
                 "distance walked.")
    table("## Peak joint torque (N m, the largest |torque| of any joint in any step that did not fall)",
          lambda r: "-" if r.get("peak_torque") is None else f"{r['peak_torque']:.0f}")
    lines.append("")
    lines.append("Under ideal tracking the impulsive reset at the foot-strike has no torque to count: "
                 "the figure is the continuous computed torque's (eq. 7).")
    lines += ["", "## Recovery basins (start speeds brought within 1 % of the gait speed)", "",
              "| controller | in one step (rad/s) | in N steps (rad/s) |", "|---|---|---|"]
    for c in ctrls:
        b = summary["controllers"][c]["basin"]

        def rng(pair: list[float | None]) -> str:
            return "none" if pair[0] is None else f"[{pair[0]:.2f}, {pair[1]:.2f}]"

        lines.append(f"| {c} | {rng(b['one_step'])} | {rng(b['n_step'])} (N = {b['steps']}) |")
    if plots:
        lines += [""] + [f"![{f}]({f})" for f in ("mfpt.png", "basins.png", "errors.png")]
    return "\n".join(lines) + "\n"
