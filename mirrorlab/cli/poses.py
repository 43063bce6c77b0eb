"""``poses``: a pose set (poses visited under random movement) written to a .npz file, or a named pose or
sequence pool."""
from __future__ import annotations

from mirrorlab.cli.validate import FRAMES, POSES, SEED, flag, writable
from mirrorlab.core.errors import MirrorlabError
from mirrorlab.envs import get_agent
from mirrorlab.envs.poses import make_named_pool, pool_path, random_movement
from mirrorlab.envs.sequences import make_named_sequences, sequence_path


def add_parser(sub) -> None:
    p = sub.add_parser("poses", help="write a pose set made by random movement")
    p.add_argument("--env", default="reacher")
    p.add_argument("--n", type=POSES, default=1000, help="number of poses")
    p.add_argument("--seed", type=SEED, default=1)
    p.add_argument("--hold", type=FRAMES, default=10, help="frames each random action is held")
    p.add_argument("--pool", choices=("train", "test"),
                   help="write the named pool instead (its own size, seed and hold; --out defaults to "
                        "data/poses/<env>-<pool>.npz, the file training and evaluation read)")
    p.add_argument("--sequences", choices=("train", "test"),
                   help="write the named sequence pool instead (moving targets: 100 sequences of 300 connected "
                        "poses; --out defaults to data/sequences/<env>-<pool>.npz)")
    p.add_argument("--out", help=".npz file (required without --pool or --sequences)")


def run(a) -> int:
    with flag("--env"):
        agent = get_agent(a.env)
    if a.out:
        writable("--out", a.out, suffixes=(".npz",))  # what --pose-set reads
    if a.sequences:
        if a.pool:
            raise MirrorlabError("--sequences: writes a sequence pool, --pool a pose pool: give one of them")
        pool, out = make_named_sequences(agent, a.sequences), a.out or sequence_path(a.env, a.sequences)
        pool.save(out)
        print(f"wrote {len(pool)} {a.env} sequences of {pool.frames} poses to {out}")
        return 0
    if a.pool:
        poses, a.out = make_named_pool(agent, a.pool), a.out or pool_path(a.env, a.pool)
    elif not a.out:
        raise MirrorlabError("poses needs --out FILE.npz (or --pool train|test for a named pool)")
    else:
        poses = random_movement(agent, a.n, a.seed, hold=a.hold)
    poses.save(a.out)
    print(f"wrote {len(poses)} {a.env} poses to {a.out}")
    return 0
