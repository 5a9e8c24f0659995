"""The two readings side by side (issue 42): the first study (``results/literal/``, the suite read
literally) and the second (``results/``, the calibrated tasks), claim by claim.

- ``PAPER_SENTENCES``: each claim's sentence as the paper writes it (Sec. V-B, ``laser_paper.tex``).
- ``claim_verdicts(root)``: each claim's verdict in one results root, by that root's rules
  (``report_rules.rules_for``), as its REPORT.md's verdict table gives it.
- ``sentence_lines(study, literal)``: the report's table of the paper's sentences against both
  readings' verdicts.
- ``plot_both_studies(literal, study, path)``: a row per claim of the paper (Exp1-3), the literal
  reading left and the second study right, each panel LASER's and the baseline's return curves as
  the paper's figures draw them, the paper's threshold and the steps the paper reports reaching it.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from laser_lib.thresholds import PAPER_THRESHOLDS
from laser_lib.verdicts import CLAIMS, judge

# The paper's own words for each claim (Sec. V-B, Exp1-3); the OSC claims are ours, not the paper's.
PAPER_SENTENCES = {
    "Exp1 Door": "In Door, SAC achieves and maintains a reward of over 100 zero-shot in the LASER action space, "
                 "while it takes 500,000 steps to achieve the same reward in the original action space.",
    "Exp1 Wipe": "In the Wipe task, SAC reaches a reward of 300 in 600,000 steps with LASER, compared to in "
                 "1.5 million in the original action space.",
    "Exp2 Door damped": "In Door variant, we reach a reward of 100 zero-shot in the LASER action space, compared "
                        "to in over 200,000 steps in the original action space.",
    "Exp2 Wipe circles": "In the Wipe variant, SAC reaches a reward of 300 in 600,000 steps with LASER, only "
                         "achieving the same performance in 1.4 million steps in the original action space.",
    "Exp3 online Door": "SAC in the action space learned simultaneously with online LASER has [sic] converges "
                        "faster than SAC in the original action space (Fig. 4).",
    "Exp3 online Wipe": "SAC in the action space learned simultaneously with online LASER has [sic] converges "
                        "faster than SAC in the original action space (Fig. 4).",
    "LASER vs OSC, Door": "(not in the paper)",
    "LASER vs OSC, Wipe": "(not in the paper)",
}
# Where the paper says each side reaches its threshold: claim -> {side: env steps} (Sec. V-B; Exp2
# Door's original space "over 200,000", drawn at 200k). Exp3 gives no numbers.
PAPER_POINTS = {
    "Exp1 Door": {"laser": 0, "baseline": 500_000},
    "Exp1 Wipe": {"laser": 600_000, "baseline": 1_500_000},
    "Exp2 Door damped": {"laser": 0, "baseline": 200_000},
    "Exp2 Wipe circles": {"laser": 600_000, "baseline": 1_400_000},
}
DRAWN = [c for c in CLAIMS if c.name.startswith("Exp")]  # the paper's claims (its Figs. 2-4)


def claim_verdicts(results: str | Path) -> dict[str, str]:
    """{claim name: its verdict} in ``results`` by that root's rules, as its report's verdict table
    has it ("not measured" where the claim's experiment has no summary yet)."""
    from laser_lib.report_rules import rules_for
    from laser_lib.report_tables import zero_action_returns

    results = Path(results)
    rules, zero = rules_for(results, None), zero_action_returns(results)
    out = {}
    for claim in CLAIMS:
        path = results / claim.experiment / "summary.csv"
        if not path.is_file():
            out[claim.name] = "not measured"
            continue
        out[claim.name] = judge(claim, pd.read_csv(path), PAPER_THRESHOLDS.get(claim.task), zero.get(claim.task),
                                rules=rules)[3]
    return out


def sentence_lines(study: str | Path, literal: str | Path) -> list[str]:
    """The report's section: each claim's sentence in the paper beside the literal reading's verdict
    (``literal``) and the second study's (``study``); [] when ``literal`` is not there."""
    if not Path(literal).is_dir():
        return []
    ours, first = claim_verdicts(study), claim_verdicts(literal)
    lines = ["", "## The paper's sentences and both readings' verdicts", "",
             "Each claim as the paper's Sec. V-B writes it, the verdict of the first study (the suite read literally, "
             "`results/literal/REPORT.md`, its rules) and of this one (the calibrated tasks, the rules above).", "",
             "| claim | the paper | literal reading | second study |", "|---|---|---|---|"]
    lines += [f"| {c.name} | {PAPER_SENTENCES[c.name]} | {first[c.name]} | {ours[c.name]} |" for c in CLAIMS]
    return lines


def _panel(ax, results: Path, claim, reps: int) -> str:
    """One claim's curves from one root on ``ax``: LASER's and the baseline's line and band, the
    paper's threshold and where the paper says each side reaches it. Returns what the band is."""
    import matplotlib.pyplot as plt

    from laser_lib.captions import steps_k
    from laser_lib.curves import original_space_curves, study_curves
    from laser_lib.report_rules import LITERAL, rules_for
    from laser_lib.stats import curve_bands

    rules = rules_for(results, None)
    curves = study_curves(results, claim.experiment) if (results / claim.experiment).is_dir() else pd.DataFrame()
    if claim.experiment in ("offline", "online") and (curves.empty or claim.baseline not in set(curves["variant"])):
        curves = pd.concat([curves, original_space_curves(results)], ignore_index=True)  # the experts, before LASER's
    sides = {"laser": claim.laser, "baseline": claim.baseline}
    if not curves.empty:
        curves = curves[(curves["task"] == claim.task) & curves["variant"].isin(sides.values())]
    threshold = PAPER_THRESHOLDS.get(claim.task)
    ax.axhline(threshold, color="grey", linestyle="--", linewidth=1, label=f"paper's threshold {threshold:g}")
    for (side, variant), colour in zip(sides.items(), ("C0", "C1")):
        step = PAPER_POINTS.get(claim.name, {}).get(side)
        if step is not None:  # the paper's point: that side reaches the threshold at that step
            ax.plot([step], [threshold], marker="*", markersize=11, color=colour, linestyle="none",
                    markeredgecolor="black", label=f"paper: {variant} reaches it")
    if curves.empty:
        ax.text(0.5, 0.5, "no runs yet", transform=ax.transAxes, ha="center", va="center", color="grey")
        ax.set_xlim(0, max([*PAPER_POINTS.get(claim.name, {}).values(), 100_000]) * 1.05)
    else:
        bands = curve_bands(curves, reps=reps, rules=None if rules is LITERAL else rules)
        for (side, variant), colour in zip(sides.items(), ("C0", "C1")):
            g = bands[bands["variant"] == variant]
            if g.empty:
                continue
            ax.plot(g["env_steps"], g["iqm"], color=colour, label=f"{variant} (n={g['seeds'].max()})")
            if g["seeds"].max() > 1:
                ax.fill_between(g["env_steps"], g["ci_low"], g["ci_high"], color=colour, alpha=0.2)
    ax.xaxis.set_major_formatter(plt.FuncFormatter(steps_k))
    ax.set(xlabel="env steps", ylabel="return")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return "IQM over seeds, 95% CI band" if rules is LITERAL else f"under {rules.ci_seeds} seeds the mean and range"


def plot_both_studies(literal: str | Path, study: str | Path, path: str | Path | None = None, reps: int = 500):
    """A row per claim of the paper (``DRAWN``), the literal reading (left) and the second study
    (right), each on its own return scale; writes ``path`` (PNG) when given; returns the figure."""
    import matplotlib

    matplotlib.use("Agg") if path is not None else None
    import matplotlib.pyplot as plt

    from laser_lib.captions import place_caption, save_png

    roots = {"literal reading (results/literal)": Path(literal), "second study (results)": Path(study)}
    fig, axes = plt.subplots(len(DRAWN), 2, figsize=(10, 3.3 * len(DRAWN)), squeeze=False)
    bands = {}
    for row, claim in zip(axes, DRAWN):
        for ax, (name, root) in zip(row, roots.items()):
            bands[name] = _panel(ax, root, claim, reps)
            ax.set_title(f"{claim.name}: {name}", fontsize=9)
    fig.suptitle("The paper's claims, both readings: LASER (C0) against its baseline (C1)")
    caption = ("Each row one claim of the paper (Sec. V-B, Figs. 2-4), on the task of that reading: left the first "
               "study (the suite read literally: Door at +-1 Nm, Wipe at horizon 250), right the second (the "
               "calibrated tasks: Door at 10 Nm per unit action, Wipe at horizon 1000), each panel on its own "
               "return scale (an opened door pays thousands an episode, the literal door's returns stay in the hundreds). "
               "Lines: each side's return over seeds ("
               + "; ".join(f"{k.split(' (')[0]}: {v}" for k, v in bands.items())
               + "). Dashed: the paper's threshold; stars: the env steps at which the paper says each side reaches it "
               "(Exp2 Door's original space: 'over 200,000'). Exp3's baseline is Exp1's original space.")
    place_caption(fig, caption, top=0.97)
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        save_png(fig, path, dpi=110)
    return fig
