"""``dataset``: the understanding dataset, pictures of the agent's own poses (or of the human mimicking them)
and their states."""
from __future__ import annotations

from mirrorlab.cli.validate import SEED, choose, flag, whole, writable
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.envs import get_agent
from mirrorlab.human.arms import GEOMETRY
from mirrorlab.training.dataset import SOURCES, make_dataset


def add_parser(sub) -> None:
    p = sub.add_parser("dataset", help="make the understanding dataset by random movement")
    p.add_argument("--env", default="reacher")
    p.add_argument("--train", type=whole(1, "pictures"), default=200_000, help="training pictures (200000)")
    p.add_argument("--val", type=whole(1, "pictures"), default=100_000, help="validation pictures (100000)")
    p.add_argument("--seed", type=SEED, default=0)
    p.add_argument("--image-size", type=whole(8, "pixels"), default=40, help="picture side in pixels (40)")
    p.add_argument("--workers", type=whole(1, "processes"), default=None, help="parallel processes (default: one per core)")
    p.add_argument("--source", default="self",
                   help="whose pictures: self (default, the agent's own body) or human (the human in the mirror "
                        "mimicking the agent's poses; humanoid and pepper)")
    p.add_argument("--out", required=True, help="dataset folder")


def run(a) -> int:
    with flag("--env"):
        agent = get_agent(a.env)
    choose("--source", a.source, SOURCES, "picture source")
    if a.source == "human" and agent.name not in GEOMETRY:
        raise MirrorlabError(f"--source human: {a.env} has no arms for a human to mimic: use --env humanoid or "
                             f"pepper")
    writable("--out", a.out, "folder")
    out = make_dataset(a.env, a.out, train=a.train, val=a.val, seed=a.seed, image_size=a.image_size,
                       workers=a.workers, source=a.source)
    whose = f"the human mimicking {a.env}" if a.source == "human" else a.env
    print(f"wrote {a.train} training and {a.val} validation pictures of {whose} to {out}")
    return 0
