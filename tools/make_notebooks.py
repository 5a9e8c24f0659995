"""Regenerate the experiment notebooks' skeletons (run once; the .ipynb files are the source after).

The ``parameters`` cell of each notebook is written from its config dataclass in
laser_lib/configs.py (field, type, literal default, the field's comment), so the two agree;
tests/test_notebooks.py checks that they still do.
"""

from __future__ import annotations

import ast
import dataclasses
import re
import sys
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from laser_lib import configs  # noqa: E402

KERNEL = {"name": "python3", "display_name": "Python 3 (laser .venv)", "language": "python"}


def field_comments(cls) -> dict[str, str]:
    """field name -> trailing comment in the class body of ``cls`` or of its dataclass bases."""
    source = (ROOT / "laser_lib/configs.py").read_text()
    lines, out = source.splitlines(), {}
    wanted = [c.__name__ for c in cls.__mro__]
    for node in ast.parse(source).body:
        if isinstance(node, ast.ClassDef) and node.name in wanted:
            for stmt in node.body:
                if isinstance(stmt, ast.AnnAssign) and "  # " in lines[stmt.lineno - 1]:
                    out.setdefault(stmt.target.id, lines[stmt.lineno - 1].split("  # ", 1)[1])
    return out


def parameters_cell(cls, overrides: dict) -> str:
    comments = field_comments(cls)
    lines = [f"# Parameters (papermill injects a cell after this one). Fields of laser_lib.configs.{cls.__name__}."]
    for f in dataclasses.fields(cls):
        default = overrides.get(f.name, f.default if f.default is not dataclasses.MISSING else f.default_factory())
        typ = f.type if isinstance(f.type, str) else f.type.__name__
        value = repr(default)
        if isinstance(default, int) and not isinstance(default, bool) and abs(default) >= 10_000:
            value = f"{default:_}"
        ast.literal_eval(value.replace("_", "")) if not isinstance(default, str) else None
        lines.append(f"{f.name}: {typ} = {value}  # {comments.get(f.name, '')}")
    return "\n".join(lines)


def notebook(title: str, intro: str, cls, overrides: dict, body: list[tuple[str, str]]) -> nbformat.NotebookNode:
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = KERNEL
    nb.metadata["language_info"] = {"name": "python"}
    params = nbformat.v4.new_code_cell(parameters_cell(cls, overrides))
    params.metadata["tags"] = ["parameters"]
    nb.cells = [nbformat.v4.new_markdown_cell(f"# {title}\n\n{intro}"), nbformat.v4.new_code_cell(SETUP), params]
    for kind, src in body:
        nb.cells.append(nbformat.v4.new_markdown_cell(src) if kind == "md" else nbformat.v4.new_code_cell(src))
    return nb


# Runs before the parameters cell: what is defined here is not a parameter; any other name that
# papermill's injected cell defines is one the config lacks, and the config cell raises naming it.
SETUP = """import pandas as pd
from IPython.display import Image, Markdown, display

from laser_lib import analysis, configs
from laser_lib import experiments as ex

_before_parameters = set(globals())
"""


def config_cell(cls) -> str:
    """The cell after the parameters: the typed config, checked (unknown names, types, values)."""
    return f"cfg = configs.{cls.__name__}.from_namespace(globals(), before=_before_parameters)\ncfg"

# --- issue 17: the online notebook's LASER-health section (its text) ---
ONLINE_SPACE_MD = ("## Did the LASER space hold together while the policy trained it?\n\n"
                   "Eq. 1 (`laser_rec`) is in standardised units: predicting the mean action scores the "
                   "action dimension (7-8), a working model is well below it. Below: the KL of each latent "
                   "dim (Eq. 3), the share of the actor's action entries at the box's edge (the decoder's "
                   "tanh output cannot leave the box), the latent box with the policy's mean action "
                   "change at each refit (`laser_refit_every`), and the normalisers' smallest std (Eq. 1 "
                   "weighs an action entry by 1/std^2; `laser_refit_rows`).")

NOTEBOOKS = {
    "00_experts.ipynb": notebook(
        "Experts: SAC in the original action space, and its expert episodes",
        "Paper Sec. IV-C / Exp1: an expert is trained to convergence in the original action space of a base "
        "task, then rolled out for 1,000 episodes; LASER is fitted on these (s, a, s') tuples. "
        "`reuse_expert` takes a committed expert policy instead of training one (`retrain=True` trains anyway).",
        configs.ExpertConfig, {"run_dir": "results/experts/door-s0"},
        [("code", config_cell(configs.ExpertConfig)),
         ("code", "result = ex.run_expert(cfg)"),
         ("md", "## Expert training curve"),
         ("code", "if result['curve'] is not None:\n"
                  "    analysis.plot_curves(result['curve'], title=f'SAC expert on {cfg.task}')\n"
                  "    display(result['curve'])"),
         ("md", "## Expert data"),
         ("code", "pd.Series(result['data'].metadata)")]),
    "01_offline.ipynb": notebook(
        "Exp1: SAC in the original, OSC and offline-LASER action spaces",
        "Paper Fig. 2: SAC in a LASER space fitted offline on expert data converges faster than SAC in the "
        "original space. One run = one task x variant x seed; `variant` is `original`, `osc` (the analytical "
        "action space, not in the paper) or a LASER variant (CDVAE = LASER, and its ablations).",
        configs.OfflineConfig, {"run_dir": "results/offline/door-CDVAE-s0"},
        [("code", config_cell(configs.OfflineConfig)),
         ("code", "result = ex.run_offline(cfg)"),
         ("md", "## Reward curve"),
         ("code", "analysis.plot_curves(result['curve'], title=f'{cfg.task}: SAC in {cfg.variant} space')\n"
                  "result['curve']"),
         ("md", "## LASER training (when this run fitted one)"),
         ("code", "if result['laser_history'] is not None:\n"
                  "    analysis.plot_laser_history(result['laser_history'])")]),
    "02_transfer.ipynb": notebook(
        "Exp2: the offline LASER space on a new task instance",
        "Paper Fig. 3: a LASER fitted on a base task's expert data (`door`, `wipe`) drives SAC on a transfer "
        "task (`door_damped`: hinge damping x5; `wipe_circles`: dirt on circles), compared with SAC in the "
        "original space of the transfer task. The paper reads the zero-shot return at step 0.",
        configs.OfflineConfig, {"task": "door_damped", "run_dir": "results/transfer/door_damped-CDVAE-s0",
                          "laser_from": "results/offline"},
        [("code", config_cell(configs.OfflineConfig)),
         ("code", "result = ex.run_offline(cfg)"),
         ("md", "## Reward curve"),
         ("code", "analysis.plot_curves(result['curve'], title=f'{cfg.task}: SAC in {cfg.variant} space')\n"
                  "result['curve']")]),
    "03_online.ipynb": notebook(
        "Exp3: LASER learned online, while the policy learns",
        "Paper Fig. 4: the policy is an MLP head followed by the LASER decoder; LASER updates on the replay "
        "buffer alternate with SAC updates, and actor gradients flow into the decoder (`online`; "
        "`online_nograd` is the ablation without them).",
        configs.OnlineConfig, {"run_dir": "results/online/door-online-s0"},
        [("code", config_cell(configs.OnlineConfig)),
         ("code", "result = ex.run_online(cfg)"),
         ("md", "## Reward curve and LASER losses on replay batches"),
         ("code", "analysis.plot_curves(result['curve'], title=f'{cfg.task}: SAC, {cfg.variant}')\n"
                  "analysis.plot_online_losses(result['curve'])\n"
                  "result['curve']"),
         # --- issue 17: the online LASER's own health (laser_lib/online_plots.py) ---
         ("md", ONLINE_SPACE_MD),
         ("code", "from laser_lib.online_plots import kl_per_dim, plot_laser_space\n\n"
                  "plot_laser_space(result['curve'])\n"
                  "kl_per_dim(result['curve'])")]),
    "04_qualitative.ipynb": notebook(
        "Exp4: the learned latent space on Wipe",
        "Paper Figs. 6-7: (a) the mean of each latent dim of the encoder output over expert rollouts (the "
        "paper saw 2 of 4 dims used); (b) end-effector paths under sinusoidal latent traversals (the paper saw "
        "motion parallel to the table). We add a measured alignment: the share of end-effector displacement "
        "in the table plane, LASER vs the original action space, and rollout clips of final policies.",
        configs.QualitativeConfig, {},
        [("code", config_cell(configs.QualitativeConfig)),
         ("code", "result = ex.run_qualitative(cfg)"),
         ("md", "## Exp4a: latent dimensions"),
         ("code", "display(result['activity'])\ndisplay(Image(filename=str(result['figures']['fig6'])))"),
         ("md", "## Exp4b: latent traversals and their alignment with the table plane"),
         ("code", "display(result['alignment'].groupby('action_space')['plane_share'].describe())\n"
                  "display(Image(filename=str(result['figures']['fig7'])))\n"
                  "display(Image(filename=str(result['figures']['alignment'])))"),
         ("md", "## Rollout clips of final policies\n\nGIF files beside this notebook (in its run folder), shown "
                "from the file, not embedded."),
         ("code", "display(Markdown('\\n'.join(f'- [{clip.name}]({clip.name}): ![{clip.name}]({clip.name})' "
                  "for clip in result['clips'])))")]),
}

if __name__ == "__main__":
    for name, nb in NOTEBOOKS.items():
        nbformat.write(nb, ROOT / "notebooks" / name)
        print("wrote", name)
