"""The bootstrap interval over seeds and poses (mirrorlab.evaluation.intervals)."""
import pytest

from mirrorlab.core.errors import MirrorlabError
from mirrorlab.evaluation.intervals import bootstrap_interval


def test_the_interval_holds_the_mean_and_widens_with_the_seeds_spread():
    even = bootstrap_interval([(990, 1000)] * 3)
    spread = bootstrap_interval([(1000, 1000), (990, 1000), (970, 1000)])
    assert even[0] < 0.99 < even[1]
    assert spread[0] < (1000 + 990 + 970) / 3000 < spread[1]
    assert spread[1] - spread[0] > 2 * (even[1] - even[0])  # the seeds' spread is seen, not only the poses'


def test_fewer_poses_give_a_wider_interval_and_all_reached_stays_at_one():
    many, few = bootstrap_interval([(950, 1000)]), bootstrap_interval([(95, 100)])
    assert few[1] - few[0] > 2 * (many[1] - many[0])
    assert bootstrap_interval([(100, 100), (100, 100)]) == (1.0, 1.0)


@pytest.mark.parametrize("counts", [[], [(5, 0)], [(11, 10)], [(-1, 10)]])
def test_bad_counts_are_one_line(counts):
    with pytest.raises(MirrorlabError, match="bootstrap_interval"):
        bootstrap_interval(counts)
