"""``understand``: the understanding network trained on a dataset (progress bar, log.csv, best.pt, --resume)."""
from __future__ import annotations

from mirrorlab.cli.validate import SEED, choose, flag, real, whole, writable
from mirrorlab.learning.understanding import KINDS
from mirrorlab.training.dataset import read_meta
from mirrorlab.training.understanding_training import train_understanding


def add_parser(sub) -> None:
    p = sub.add_parser("understand", help="train the understanding network")
    p.add_argument("--dataset", required=True, help="dataset folder made by `dataset`")
    p.add_argument("--epochs", type=whole(1, "epochs"), default=20)
    p.add_argument("--batch", type=whole(1, "pictures"), default=1024, help="minibatch size (1024, the thesis)")
    p.add_argument("--lr", type=real(above=0), default=3e-4, help="Adam learning rate (3e-4, the thesis)")
    p.add_argument("--anneal", action="store_true",
                   help="take the learning rate linearly from --lr to 0 over the run (the recipes do)")
    p.add_argument("--seed", type=SEED, default=0)
    p.add_argument("--out", required=True, help="run folder (log.csv, last.pt, best.pt)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its last.pt")
    p.add_argument("--network", default="understanding",
                   help="understanding (default: picture -> pose), pixels (the pixel approaches' embedding, "
                        "pretrained to read both poses of an (image, target image) pair; use it with "
                        "train --set init_pixels=OUT/best.pt) or target-pixels (the same embedding reading "
                        "the target pose alone: a combined run grafts a modular policy onto it)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(a) -> int:
    choose("--network", a.network, KINDS)
    with flag("--dataset"):
        read_meta(a.dataset)
    writable("--out", a.out, "folder")
    out = train_understanding(a.dataset, a.out, epochs=a.epochs, batch=a.batch, lr=a.lr, seed=a.seed,
                              resume=a.resume, progress=not a.no_progress, network=a.network,
                              anneal=a.anneal)
    print(f"done: {out}/best.pt (lowest validation error), {out}/last.pt, {out}/log.csv")
    return 0
