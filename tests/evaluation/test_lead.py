"""Leading a moving target (mirrorlab.evaluation.lead): the same network, aimed k frames ahead along the velocity."""
import numpy as np
import pytest
import torch

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.evaluation.lead import DANCE_LEAD, HUMANOID_LEAD, THESIS_DANCE_LEAD, TRACKING_LEAD, Lead, choose_lead
from mirrorlab.learning.loaders import load_policy
from mirrorlab.core.paths import DATA
from mirrorlab.results.table_10 import TABLE_10, TrackingRow, table_10

TRACKER = DATA / "reacher-tracking" / "last.pt"


def _obs(velocity):
    g = torch.Generator().manual_seed(0)
    return {"state": torch.randn(3, 6, generator=g, dtype=torch.float64) * 0.1,
            "target_state": torch.randn(3, 4, generator=g, dtype=torch.float64) * 0.1,
            "target_velocity": torch.full((3, 4), velocity, dtype=torch.float64)}


def test_a_still_target_is_not_led_and_a_moving_one_is_aimed_ahead():
    policy, _ = load_policy(TRACKER)
    policy = policy.double()
    led = Lead(policy, 2)
    still = _obs(0.0)
    assert torch.equal(led.act(still), policy.act(still))
    moving = _obs(0.01)
    ahead = {**moving, "target_state": moving["target_state"] + 0.02}
    assert torch.allclose(led.act(moving), policy.act(ahead), atol=0, rtol=0)
    assert not torch.allclose(led.act(moving), policy.act(moving))


def test_a_policy_without_the_velocity_input_cannot_lead():
    static, _ = load_policy(DATA / "reacher-modular" / "last.pt")
    with pytest.raises(MirrorlabError, match="needs a tracking policy"):
        Lead(static, 2)


def test_table_10_has_the_led_rows_and_their_command_prints_them(capsys):
    from mirrorlab.__main__ import main

    led = [r for r in TABLE_10 if r.lead is not None and r.checkpoint == "reacher-tracking/last.pt"]
    # the reacher's tracker has led rows only where the rule leads it at all
    every = {(n, t) for n in (10, 3, 1) for t in ("ground-truth", "understand")}
    assert {(r.moving, r.targets) for r in led} == (every if TRACKING_LEAD else set())
    assert all(r.lead == TRACKING_LEAD for r in led)
    humanoid = [r for r in TABLE_10 if r.lead is not None and r.checkpoint == "humanoid-tracking/last.pt"]
    assert {r.moving for r in humanoid} == {10, 3, 1} and all(r.lead == HUMANOID_LEAD for r in humanoid)
    [result] = table_10([TrackingRow("led", "reacher-tracking/last.pt", 1, sequences=2, lead=2)])
    assert result["command"].endswith("--sequences 2 --seed 1 --lead 2")
    assert main(result["command"].split()[3:]) == 0
    printed = dict(line.split(None, 1) for line in capsys.readouterr().out.splitlines() if line.strip())
    assert int(printed["lag_frames"]) == result["lag_frames"]
    assert float(printed["mean_potential"]) == pytest.approx(result["mean_potential"])


@pytest.mark.parametrize("run, leads, lead", [("reacher-tracking", (0, 1, 2, 3, 4), TRACKING_LEAD),
                                              ("humanoid-tracking", (0, 1, 2, 3, 4, 5, 6), HUMANOID_LEAD),
                                              ("humanoid-dance-tracking", (0, 1, 2), DANCE_LEAD),
                                              ("humanoid-thesis-dance-tracking", (0, 1, 2), THESIS_DANCE_LEAD)])
def test_each_shipped_trackers_lead_is_what_the_rule_picks_on_validation(run, leads, lead):
    """TRACKING_LEAD, HUMANOID_LEAD and DANCE_LEAD are choose_lead's pick for the shipped trackers (validation
    sequences, never the reported ones or a clip; each on the body it was trained on): a tracker retrained and
    shipped without its lead re-chosen fails here."""
    policy, ckpt = load_policy(DATA / run / "last.pt")
    chosen, swept = choose_lead(policy, ckpt["env"], ckpt["env_kwargs"], list(leads))
    assert chosen == lead, swept
