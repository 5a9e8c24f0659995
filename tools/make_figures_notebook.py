"""Write notebooks/05_figures.ipynb (run once; the .ipynb is the source after, like
tools/make_notebooks.py's). It rebuilds and shows the paper's figures and tables from a results
folder; `make figures` executes it."""

import nbformat
from pathlib import Path
nb = nbformat.v4.new_notebook()
nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3 (laser .venv)", "language": "python"}
nb.metadata["language_info"] = {"name": "python"}
md = """# The paper's figures and tables, from `results/` (no training)

Reads the finished runs under `results` (the committed study by default) and rebuilds every table,
figure and `REPORT.md` with `laser_lib.analysis.build_study`, the same call as `make figures`; then
shows them here:

- **the experts**: their curves and which seed is the expert (`python -m laser_lib.experts`);
- **Fig. 2 (Exp1)**: SAC in the original, LASER and OSC action spaces on Door and Wipe, and
  LASER's ablations in a figure of their own, to the budget they trained to;
- **Fig. 3 (Exp2)**: the transfer tasks (Door damped, Wipe circles);
- **Fig. 4 (Exp3)**: online LASER against the original space;
- **Fig. 6, Fig. 7 and the alignment chart (Exp4)**: latent usage and latent traversals on Wipe;
- **the KL weight** (not in the paper): latent usage and return as `beta_kl` goes 0.01, 0.1, 1;
- each experiment's summary table (IQM and 95% CI over seeds at budgets, steps to the thresholds)
  and the report's verdicts.

Nothing is trained or rolled out: a reader who edits `laser_lib/analysis.py` or `laser_lib/report.py`
reruns this notebook to see the figures change."""
params = """# Parameters (papermill injects a cell after this one).
results: str = 'results'  # results root (relative to the repository root, or absolute): its runs are read, its tables/figures rebuilt
bootstrap_reps: int = 2000  # stratified-bootstrap resamples of each IQM's 95% CI
profile: str = 'study'  # the profile the runs were made with: the report lists its runs not finished yet"""
build = """import os
from pathlib import Path

from IPython.display import Markdown, display

import laser_lib
from laser_lib import analysis
from laser_lib.runrecord import finished_run

root = Path(laser_lib.__file__).resolve().parents[1] / results  # an absolute `results` stays as it is
if not root.is_dir():
    raise FileNotFoundError(f"results folder not found: {root}")
if bootstrap_reps < 100:
    raise ValueError(f"bootstrap_reps must be >= 100, got {bootstrap_reps}")
if not any(finished_run(curve.parent) for curve in root.glob("*/*/curve.csv")):
    raise FileNotFoundError(f"no finished run with a curve under {root}")
summaries = analysis.build_study(root, reps=bootstrap_reps, profile=profile or None)
print("rebuilt:", ", ".join(sorted(summaries)), "| figures in", root / "figures")


def show(path: Path) -> None:
    \"\"\"The figure as a link relative to the kernel's folder, where this notebook sits (Jupyter: notebooks/;
    make figures: the results root, where it writes the executed copy), so the copy holds no image.\"\"\"
    display(Markdown(f"![{path.name}]({os.path.relpath(path)})"))"""
experts = """display(Markdown("## The experts (original-space SAC; Exp1's original-space runs)"))
if (root / "figures" / "experts.png").is_file():
    show(root / "figures" / "experts.png")
if (root / "experts" / "choice.md").is_file():
    display(Markdown((root / "experts" / "choice.md").read_text()))"""
curves = """for experiment, figure in analysis.FIGURES.items():
    if experiment not in summaries:
        display(Markdown(f"## {experiment}: no runs yet"))
        continue
    display(Markdown(f"## {experiment}"))
    show(root / "figures" / figure)
    if experiment == "offline" and (root / "figures" / analysis.ABLATION_FIGURE).is_file():
        show(root / "figures" / analysis.ABLATION_FIGURE)  # Fig. 2's ablations, to their own budget
    display(summaries[experiment].drop(columns="values"))"""
qual = """display(Markdown("## Exp4: latent usage and traversals (Wipe); LASER's KL weight"))
shown = [p for name in ("fig6_latent_dims.png", "fig7_traversals.png", "plane_alignment.png", "beta_kl_latent_usage.png")
         if (p := root / "figures" / name).is_file()]
for path in shown:
    show(path)
if not shown:
    print("no qualitative run yet")"""
report = """display(Markdown((root / "REPORT.md").read_text()))"""
cp = nbformat.v4.new_code_cell(params); cp.metadata["tags"] = ["parameters"]
nb.cells = [nbformat.v4.new_markdown_cell(md), cp, nbformat.v4.new_code_cell(build),
            nbformat.v4.new_code_cell(experts), nbformat.v4.new_code_cell(curves), nbformat.v4.new_code_cell(qual),
            nbformat.v4.new_markdown_cell("## The report"), nbformat.v4.new_code_cell(report)]
for c in nb.cells:
    c.pop("id", None)
nbformat.write(nb, Path(__file__).resolve().parents[1] / "notebooks" / "05_figures.ipynb")
