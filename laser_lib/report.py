"""The report (``<results>/REPORT.md``), written from the summary tables: the paper's claims against
ours, then the other tables. Three modules, one job each:

- ``laser_lib.verdicts``: the claims and how two sides' statistics become a verdict, by the rules of
  the study (``laser_lib.report_rules``: ``LITERAL`` for the first study, ``results/literal/``;
  ``STUDY`` for the second, ``results/``);
- ``laser_lib.report_tables``: the report's other tables and lines (provenance, runs not done,
  ablations, the online LASER, yardsticks, experts, the KL weight);
- this module: the markdown (``write_report``: the verdict table a line a claim, numbered notes under
  it, then the other sections). Its names from the other two stay importable from here.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from laser_lib.report_rules import ReportRules, rules_for
from laser_lib.report_tables import (  # noqa: F401  (the report's names, importable from here as before)
    DIRTY_TRAINING, DIVERGED_REC_RATIO, REPO, _provenance, _run_files, _smallest_action_std, _training_compute,
    ablation_lines, dirty_lines, dirty_runs, evaluation_swing, evaluation_swing_lines, expert_lines,
    claim_markers_note, latent_usage_lines, online_health, online_health_lines, runs_not_done, task_scale_path,
    wipe_markers_note,
    yardstick_lines, zero_action_returns)
from laser_lib.verdicts import (  # noqa: F401
    ABLATIONS, CLAIMS, MIN_SEEDS, PLANE_SHARE_PARALLEL, RULES_ADDED_LATER, THRESHOLD, Claim, _compare, _fmt,
    _is_steps, _num, _row, claim_budget, claim_statistic, compare, judge, judge_absolute, judge_beside,
    latent_dims_verdict, plane_verdict)


def _ours(claim: Claim, stat: str, summary: pd.DataFrame, rules: ReportRules, relative: dict[str, float]) -> str:
    """The verdict table's short 'ours' cell: LASER's and the baseline's estimates, e.g.
    'zero-shot return 196 vs 162 (CDVAE vs original)' (the claim's note has their intervals);
    ``relative``: task -> the relative threshold."""
    from laser_lib.thresholds import PAPER_THRESHOLDS

    laser, base = _row(summary, claim.task, claim.laser, stat), _row(summary, claim.task, claim.baseline, stat)
    if laser is None or base is None:
        return "n/a"
    steps = _is_steps(laser)
    pair = f"{_num(laser['point'], steps)} vs {_num(base['point'], steps)}"
    if claim.kind == "zero_shot":
        what = "zero-shot return"
    elif claim.kind == "steps":
        threshold = relative.get(claim.task) if rules.steps_threshold == "relative" else PAPER_THRESHOLDS.get(claim.task)
        what = "env steps to " + ("?" if threshold is None else f"{threshold:.3g}") + ":"
    else:
        what = "return"
    return f"{what} {pair} ({claim.laser} vs {claim.baseline})"


def verdict_lines(results: Path, rules: ReportRules, expert_returns: dict[str, float],
                  zero_returns: dict[str, float]) -> list[str]:
    """The claims: a table of one line each (claim, paper, ours, budget, verdict) and, under it, a
    numbered note per claim with the statistic, both sides' intervals, the verdict's reason, the
    threshold that does not decide it and what else the claim needs said."""
    from laser_lib.thresholds import BASE, EXPERT_FRACTION, PAPER_THRESHOLDS

    relative = {t: EXPERT_FRACTION * expert_returns[b] for t, b in BASE.items() if b in expert_returns}
    markers = wipe_markers_note(results) if rules.name == "study" else ""  # the Wipe claims' context
    table = ["| claim | paper | ours: LASER vs baseline | budget (env steps) | verdict |", "|---|---|---|---|---|"]
    notes = []
    for n, claim in enumerate(CLAIMS, 1):
        path = results / claim.experiment / "summary.csv"
        if not path.is_file():
            table.append(f"| {claim.name} | {claim.paper} | n/a | n/a | not measured ({n}) |")
            notes.append(f"{n}. **{claim.name}**: no {claim.experiment} runs.")
            continue
        summary = pd.read_csv(path)
        budget = claim_budget(claim, summary)
        stat, ours, theirs, verdict, reason = judge(claim, summary, PAPER_THRESHOLDS.get(claim.task),
                                                    zero_returns.get(claim.task), rules=rules)
        table.append(f"| {claim.name} | {claim.paper} | {_ours(claim, stat, summary, rules, relative)} | "
                     f"{'n/a' if budget is None else f'{budget:,}'} | {verdict} ({n}) |")
        what, beside = judge_beside(claim, summary, rules, relative)
        if rules.steps_threshold == "paper" and claim.kind != "steps":  # the deciding threshold's steps too
            beside = f"{beside}. Against the paper's threshold: {judge_absolute(claim, summary)}"
        notes.append(f"{n}. **{claim.name}** (`{stat}`): LASER ({claim.laser}) {ours}; baseline ({claim.baseline}) "
                     f"{theirs}. Why *{verdict}*: {reason}. {what[0].upper() + what[1:]}: {beside}."
                     + (f" {claim.context_for(rules.name)}." if claim.context_for(rules.name) else "")
                     + (" The LASER space's settings were selected on the base tasks (issue 41, `params/laser_space.yaml`);"
                        " the baseline's were not." if rules.name == "study" else "")
                     + _wipe_notes(results, claim, markers, rules))
    return ["", *table, "", "Notes, by the number after each verdict:", "", *notes]


def _wipe_notes(results: Path, claim, markers: str, rules: ReportRules) -> str:
    """What a Wipe-based claim's note says of markers in the second study: the experts' (``markers``,
    ``wipe_markers_note``) and each side's runs' at their last evaluation (``claim_markers_note``)."""
    from laser_lib.thresholds import BASE

    if rules.name != "study" or BASE.get(claim.task) != "wipe":
        return ""
    return "".join(f" {s}" for s in (markers, claim_markers_note(results, claim)) if s)


def write_report(results: str | Path, expert_returns: dict[str, float], profile: str | None = None) -> Path:
    """Write ``<results>/REPORT.md`` from the summary tables and Exp4's tables by the rules of its study
    (``report_rules.rules_for``: the literal reading's under ``results/literal``, else the second
    study's); return its path. With ``profile``, the report lists that profile's runs that are not
    finished yet (not for the literal reading, which is not planned again)."""
    from laser_lib.stats import iqm_ci
    from laser_lib.thresholds import EXPERT_FRACTION, PAPER_THRESHOLDS

    results = Path(results)
    rules = rules_for(results, profile)
    claimed = {claim.task for claim in CLAIMS}  # the thresholds of the tasks the claims are on
    thresholds = {task: value for task, value in PAPER_THRESHOLDS.items() if task in claimed}
    zero_returns = zero_action_returns(results)
    commits, wall, n_runs = _provenance(results)
    trained_steps, trained_s = _training_compute(results)
    literal = rules.name == "literal"
    root = "results/literal/" if literal else "results/"
    if literal:
        title = ["# LASER reproduction: report of the first study (the suite read literally)", "",
                 f"Generated by `python -m laser_lib.analysis --results results/literal --profile literal` (`make figures "
                 f"FIGURES_FROM=results/literal`) from the tables under `{root}`; do not edit by hand. The tasks "
                 "named door, wipe, door_damped and wipe_circles here are the literal reading's, now "
                 "`door_literal`, `wipe_literal`, ... (`results/literal/README.md`)."]
        statistics = ("- statistics: IQM over seeds with a 95% stratified-bootstrap CI (rliable, fixed random state). "
                      "With 3 seeds a side, as here, the IQM trims no seed (it is the mean) and the CI is the seeds' "
                      "[min, max]; the second study names them so (`report_rules.STUDY`, issue 42).")
        rules_line = ["- verdict rules are fixed in `laser_lib/report.py` (`report_rules.LITERAL`), written before any "
                      "result existed, except:", *[f"  - rule added {rule}" for rule in rules.rules_added_later()]]
    else:
        title = ["# LASER reproduction: report", "",
                 f"Generated by `python -m laser_lib.analysis` from the tables under `{root}`; do not edit by hand."]
        statistics = (f"- statistics: a side with {rules.ci_seeds} seeds or more, the IQM over seeds and its 95% "
                      "stratified-bootstrap CI (rliable, fixed random state), and a verdict needs the CIs apart; a "
                      f"side with fewer, the mean and the seeds' range (not a CI), and a verdict is at most *direction "
                      "only* unless every seed of one side beats every seed of the other. A run's return at a budget: "
                      f"the mean of its last {rules.window} evaluations up to it. A run reaches a threshold at the first "
                      f"evaluation from which {rules.sustain} in a row are at or above it; a step-0 value alone is "
                      "zero-shot.")
        rules_line = ["- verdict rules are fixed in `laser_lib/report_rules.py` (`STUDY`) and `laser_lib/report.py`, "
                      "before the second study's first run: the paper's thresholds decide, the relative one is "
                      "reported beside; a claim whose baseline meets the threshold at step 0 in every seed is "
                      f"*not measurable*; a verdict needs {rules.min_seeds} finished seeds a side."]
    lines = [*title, "",
             f"- runs: {n_runs}, code commit(s): {', '.join(sorted(commits)) or 'n/a'}"
             + (" (+dirty: the run started from a tree with uncommitted code changes; its provenance.json names "
                "them since 2026-12-18, `results/measurements/dirty_runs.md` says what they were before)"
                if any(c.endswith("+dirty") for c in commits) else ""),
             *dirty_lines(results),
             f"- compute: {trained_steps / 1e6:.2f}M env steps of training in {trained_s / 3600:.2f} h (summed over runs, "
             f"across resumes); run wall time of each run's last sitting, collection included: {wall / 3600:.2f} h",
             "- tasks: the paper's own Door and Wipe (`laser_lib.paper_tasks`), rewards on the paper's scale;",
             "  absolute thresholds (the paper's): " + ", ".join(f"{t} {v:g}" for t, v in thresholds.items()),
             *yardstick_lines(results, thresholds, {t: EXPERT_FRACTION * r for t, r in expert_returns.items()}),
             f"- relative threshold: {EXPERT_FRACTION:g} x the expert's final return per base task: "
             + ", ".join(f"{t} {EXPERT_FRACTION * r:.3g}" for t, r in sorted(expert_returns.items())),
             statistics,
             *evaluation_swing_lines(results, rules),
             "- chosen by us, not given in the paper: network sizes, learning rates, SAC settings, LASER epochs,",
             "  the online schedule, the latent box, and how the suite's tasks were carried over to robosuite 1.5",
             "  (`laser_lib/paper_tasks.py`); see `params/` and `laser_lib/`.",
             *rules_line,
             *verdict_lines(results, rules, expert_returns, zero_returns)]
    if not literal:  # issue 42: the paper's sentences against both readings, the literal one beside
        from laser_lib.both_studies import sentence_lines
        from laser_lib.head_start import section_lines

        lines += sentence_lines(results, results / "literal")
        lines += section_lines(results, rules)
    lines += ablation_lines(results, rules)
    lines += online_health_lines(results)
    lines += expert_lines(results)
    lines += ["", "## Exp4: the latent space on Wipe", ""]
    if not list((results / "qualitative").glob("*/latent_activity.csv")):
        lines.append("No qualitative run yet.")
    for qual in sorted((results / "qualitative").glob("*/")):
        activity, alignment = qual / "latent_activity.csv", qual / "plane_alignment.csv"
        if activity.is_file():
            act = pd.read_csv(activity)
            n_active = int(act["active"].sum())
            lines.append(f"- Exp4a ({qual.name}): {n_active} of {len(act)} latent dims active "
                         f"(paper: 2 of 4) -> {latent_dims_verdict(n_active)}; mean KL per dim: "
                         + ", ".join(f"{v:.3g}" for v in act["mean_kl"]))
        if alignment.is_file():
            al = pd.read_csv(alignment)
            stats = {k: iqm_ci(g["plane_share"]) for k, g in al.groupby("action_space")}
            if {"LASER", "original"} <= set(stats):
                lines.append(f"- Exp4b ({qual.name}): share of end-effector displacement in the table plane, "
                             f"LASER {stats['LASER'][0]:.3f} [{stats['LASER'][1]:.3f}, {stats['LASER'][2]:.3f}] vs "
                             f"original {stats['original'][0]:.3f} [{stats['original'][1]:.3f}, "
                             f"{stats['original'][2]:.3f}] (paper: approximately parallel to the table) -> "
                             f"{plane_verdict(stats['LASER'], stats['original'])}")
    lines += latent_usage_lines(results)
    lines += runs_not_done(results, profile, rules)
    lines += ["", "## Figures", ""] + [f"- `figures/{p.name}`" for p in sorted((results / "figures").glob("*.png"))]
    out = results / "REPORT.md"
    out.write_text("\n".join(lines) + "\n")
    return out
