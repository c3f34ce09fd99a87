"""The examples in docs/examples run, and the training ones learn."""

from __future__ import annotations

import json
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples"


def test_stock_ppo_on_the_batched_environment_learns_to_reach_the_source(run_python):
    """The stock-PPO example on four fifths of its budget and half its test episodes, on one
    core: its trained policy reaches the source in most test episodes, and in clearly more
    than the same policy untrained over the same seeds in the same run."""
    script = (
        "import json, runpy\n"
        "from trailtrack.train.ppo import use_one_core\n"
        "use_one_core()\n"
        f"main = runpy.run_path({str(EXAMPLES / 'stock_ppo_batched.py')!r})['main']\n"
        "print(json.dumps(main(timesteps=400_000, episodes=10)))\n")
    result = json.loads(run_python(script, timeout=300).splitlines()[-1])
    print(result)
    assert result["episodes"] == 10
    assert result["trained"] >= 7
    assert result["trained"] >= result["untrained"] + 4
