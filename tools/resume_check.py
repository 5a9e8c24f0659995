"""Does total_steps, or a resume, change a run's curve? Tiny Door runs (tests/test_agents.py's tiny config,
seed 3, 4 envs in workers): unbroken to 1200 and to 2000 env steps, and one killed after its first
checkpoint (400) and resumed. Run from the repository root: `.venv/bin/python tools/resume_check.py`."""
import sys
import tempfile
from pathlib import Path

import pandas as pd

from laser_lib import agents
from laser_lib.agents import train

sys.path.insert(0, "tests")  # the tests' tiny config: seconds a run
from test_agents import Interrupt, tiny_config  # noqa: E402



def killed_after_first_checkpoint(cfg) -> None:
    """Train ``cfg`` until its first checkpoint is written, then stop as a killed process would."""
    real = agents._save_checkpoint

    def save_then_stop(*args, **kwargs):
        real(*args, **kwargs)
        raise Interrupt

    agents._save_checkpoint = save_then_stop
    try:
        train(cfg)
    except Interrupt:
        pass
    finally:
        agents._save_checkpoint = real


def main() -> None:
    tmp = Path(tempfile.mkdtemp())
    kw = dict(eval_every=200, checkpoint_every=400, vec_env="workers", seed=3)
    short = train(tiny_config(tmp, "door", "short", total_steps=1200, **kw))
    long = train(tiny_config(tmp, "door", "long", total_steps=2000, **kw))
    cfg = tiny_config(tmp, "door", "resumed", total_steps=1200, **kw)
    killed_after_first_checkpoint(cfg)
    resumed = train(cfg, resume=True)
    table = pd.DataFrame({"steps": short.env_steps, "unbroken 1200": short.return_mean,
                          "unbroken 2000": long.return_mean[:len(short)], "resumed at 400": resumed.return_mean})
    print(table.to_string(index=False))


if __name__ == "__main__":
    main()
