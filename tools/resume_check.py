"""Does total_steps, or a resume, change a run's curve? Tiny Door runs (tests/test_agents.py's tiny config,
seed 3, 4 envs in workers): unbroken to 1200 and to 2000 env steps, and one killed after its first
checkpoint (400) and resumed. Run from the repository root: `.venv/bin/python tools/resume_check.py`."""
import sys
import tempfile
from pathlib import Path

import pandas as pd

from laser_lib.agents import train

sys.path.insert(0, "tests")  # the tests' tiny config (seconds a run) and their killed-run helper
from test_agents import killed_after_first_checkpoint, tiny_config  # noqa: E402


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
