"""reproduce --retrain --ray: the tiny plan as Ray tasks on a local instance (a module of its own: Ray's start-up
makes it the suite's longest test, and the test workers share modules, not tests)."""
import pytest

from mirrorlab.results.recipes import plan
from mirrorlab.results.retrain import retrain
from test_retrain import _check_finished, tiny_recipes


def test_tiny_plan_runs_on_a_local_ray_instance(tmp_path):
    ray = pytest.importorskip("ray")
    try:
        retrain(plan(runs=tmp_path, recipes=tiny_recipes()), jobs=2, ray="local", progress=False, poll_s=0.2)
    finally:
        ray.shutdown()
    _check_finished(tmp_path)
