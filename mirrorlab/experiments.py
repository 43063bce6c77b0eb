"""The thesis's experiments as data: what was run, what it scored, and mirrorlab's run of it.

Each :class:`Experiment` names the shipped run folder in ``data/`` (made by
the command in ``train``) and the thesis's result to set beside it. ``make
reproduce`` evaluates every experiment whose checkpoint ships: Table 8's
rows, Table 7's reward comparison, Table 6's Pepper runs, and Table 5's
parameter counts.
"""
from __future__ import annotations

from dataclasses import dataclass


CHECKPOINT_NOTE = (
    "best.pt (the periodic test's pick during training) unless a validation pose evaluation, "
    "`evaluate RUN/CKPT --poses 300 --seed 10001` (never the reported seed), found last.pt (the end "
    "of training, the learning rate annealed to 0) better: the periodic tests of 40-100 poses saturate "
    "or swing by 10-20 points on fine-tunes, too noisy to pick between checkpoints that differ by a few poses"
)
"""how a row's checkpoint is chosen"""


@dataclass(frozen=True)
class Experiment:
    name: str
    """short id of the row (figures are named after it)"""
    title: str
    """the row's label, as in the thesis's Table 8"""
    env: str
    approach: str
    targets: str
    """"ground-truth" or "understand": where the target state comes from at test time"""
    thesis_reached: int
    thesis_attempted: int
    train: str
    """the command that made the shipped checkpoint"""
    thesis_percent: float = 0.0
    """the rate as the thesis printed it (it rounds down: 119/123 is "96.7 %")"""
    thesis_frames: int = 5_000_000
    run: str = ""
    """the shipped run folder under data/ (default: ``name``); rows that differ only
    in their test-time targets share one"""
    checkpoint: str = "best.pt"
    """which of the run's checkpoints the row evaluates (see :data:`CHECKPOINT_NOTE`)"""

    @property
    def thesis_rate(self) -> float:
        return self.thesis_reached / self.thesis_attempted

    @property
    def folder(self) -> str:
        return self.run or self.name


def _train(approach: str, extra: str = "", run: str = "") -> str:
    return (f"python -m mirrorlab train --env reacher --approach {approach} --preset tuned --frames 1000000 "
            f"--seed 0 {extra}--out data/reacher-{run or approach}")


# the modular rows: reacher-modular (1M frames, above) fine-tuned 500k frames at lr 1e-4 with
# missed targets retried (a curriculum of the poses it could not yet take); validation
# (300 poses, seed 10001): reacher-modular/best.pt 296, this run's best.pt 296, its last.pt 300
MODULAR_RETRY = ("python -m mirrorlab train --env reacher --approach modular --preset tuned --frames 500000 "
                 "--seed 0 --set init_policy=data/reacher-modular/best.pt --set lr=1e-4 --set retry_missed=0.5 "
                 "--set best_by=poses --set test_poses=100 --out data/reacher-modular-retry --no-progress")

# the modular rows since: reacher-modular-retry/last.pt fine-tuned 1M frames with a longer horizon (gamma 0.99,
# the preset's 0.95), 200-frame training episodes, missed targets retried (retry_missed 0.8), lr 5e-5. What the
# rows above missed were nearly all targets behind the agent (shoulder near +-pi), reached too late to hold 50
# frames: the potential fell to about 0.5, rose again to 0.85 and only then fell (a greedy detour; a 0.95
# discount looks about 20 frames ahead). After this round the same poses' potential falls without rising
# (seed 10013: the 99th percentile of frames to reach 262 -> 244 with understanding-predicted targets). The
# rows evaluate last.pt (the end of training; best.pt is the periodic test's first 100/100, after 51k frames).
# Chosen on 1,000 poses each of seeds 10013 and 10014, ground truth / understanding: 997 / 998 and 998 / 996,
# against 997 / 993 and 994 / 992 for reacher-modular-retry/last.pt; the same round at gamma 0.95 (not
# shipped) 997 / 998 and 996 / 991; at gamma 0.95 with full episodes, or 150-frame ones from that round (not
# shipped), 995 / 995 each on seed 10013. On seed 10015, where nothing was chosen: 998 / 999 against 993 / 992.
# Measured afterwards (seeds 10013 / 10014, not shipped): gamma 0.99 with full episodes 989 / 979 and 992 / 986,
# with 200-frame episodes and retry 0.5 992 / 997 and 997 / 998: the 200-frame episodes carry most of the gain
MODULAR_GAMMA99 = (
    "python -m mirrorlab train --env reacher --approach modular --preset tuned --frames 1000000 --seed 0 "
    "--set init_policy=data/reacher-modular-retry/last.pt --set lr=5e-5 --set gamma=0.99 --set retry_missed=0.8 "
    "--set train_episode_frames=200 --set best_by=poses --set test_poses=100 --out data/reacher-modular-gamma99 "
    "--no-progress")

# the pixel approaches train with 5 epochs per update instead of the preset's 10 (--set epochs=5): each
# epoch over 2,048 pictures costs 2-3 s on one core, and 10 would not have finished here.
# the semi-modular rows until grafting (below), and still shipped: reacher-semi-modular (1M frames) fine-tuned 300k frames
# with the modular rows' policy as its teacher (kickstarting, PPOConfig.teacher); validation (300 poses,
# seed 10001), ground truth / understanding: reacher-semi-modular 289 / 290, this run's best.pt 299 / 297
# (its last.pt the same); the same fine-tune with retried targets and no teacher: 288
SEMI_MODULAR_TEACHER = (
    "python -m mirrorlab train --env reacher --approach semi-modular --preset tuned --frames 300000 --seed 0 "
    "--set epochs=5 --set init_policy=data/reacher-semi-modular/best.pt --set teacher=data/reacher-modular-retry/"
    "last.pt --set teacher_coef=1 --set lr=1e-4 --set best_by=poses --set test_poses=100 --set vector=sync "
    "--out data/reacher-semi-modular-teacher --no-progress")
# ... then 300k frames more from that run's best.pt, the same teacher, with missed targets retried (a
# curriculum of the poses it could not yet take) at lr 5e-5; validation, ground truth / understanding:
# seed 10001 (300 poses) reacher-semi-modular-teacher/best.pt 299 / 297, this run's last.pt 300 / 300
# (best.pt 294 / 295); seed 10002 (300 more) 294 / 294 against 300 / 299. Over the 600 validation
# poses, 593 against 600 with ground truth and 591 against 599 with understanding: more than two binomial
# spreads (about 5 poses at 99 %). On 1,000 poses of seed 10003: 986 / 986. A fourth round from this
# run's last.pt (the same settings, or retry_missed 0.8) reached 979 and 978 there: not adopted
SEMI_MODULAR_RETRY = (
    "python -m mirrorlab train --env reacher --approach semi-modular --preset tuned --frames 300000 --seed 0 "
    "--set epochs=5 --set init_policy=data/reacher-semi-modular-teacher/best.pt --set teacher=data/reacher-"
    "modular-retry/last.pt --set teacher_coef=1 --set retry_missed=0.5 --set lr=5e-5 --set best_by=poses "
    "--set test_poses=100 --set vector=sync --out data/reacher-semi-modular-retry --no-progress")

# the semi-modular rows from grafting until the longer horizon (below), still shipped: grafted (mirrorlab.graft).
# The network starts as the modular rows' policy
# (init_policy a modular checkpoint: its layer copied into the state and target-state columns, the pixel
# columns zero), then 200k frames of PPO at lr 5e-5 with missed targets retried and that policy as teacher
# (teacher_coef 1). Validation (seed 10001, 300 poses, ground truth): 300 for best.pt and last.pt (the same
# weights: the last periodic test was the best); the same run without the teacher also 300. Chosen between
# the two on 1,000 poses of seed 10011, ground truth / understanding: 997 / 993 against 996 / 988 without the
# teacher (which leans more on the pictures, pixel-column norm 0.17 against 0.065, and loses more with
# predicted targets), 985 / 985 for the chain above and 994 / 994 for the modular rows. On 1,000 poses of
# seed 10012, where nothing was chosen: 997 / 994 (the modular rows 993 / 987). 200k frames moved the pixel columns
# little (the state and target columns' norm is 6.6; the chain above's pixel columns 16): this policy is the
# modular one, adjusted by what the pictures add
SEMI_MODULAR_GRAFTED = (
    "python -m mirrorlab train --env reacher --approach semi-modular --preset tuned --frames 200000 --seed 0 "
    "--set epochs=5 --set init_policy=data/reacher-modular-retry/last.pt --set retry_missed=0.5 --set lr=5e-5 "
    "--set best_by=poses --set test_poses=100 --set vector=sync --no-progress --set teacher=data/reacher-"
    "modular-retry/last.pt --set teacher_coef=1 --out data/reacher-semi-modular-grafted")

# the combined row until grafting (below), and still shipped: reacher-combined (1M frames) kickstarted twice by the modular policy: 500k frames at
# lr 3e-4, teacher_coef 1, teacher reacher-modular/best.pt (reacher-combined-teacher), then this run: 400k
# frames at lr 1e-4, teacher_coef 10, teacher reacher-modular-retry/last.pt; validation (300 poses, seed
# 10001): reacher-combined 202, reacher-combined-teacher 259, this run 285 (best.pt and last.pt alike; the
# same second step at teacher_coef 1 and 500k frames: 271)
COMBINED_TEACHER = (
    "python -m mirrorlab train --env reacher --approach combined --preset tuned --frames 400000 --seed 0 "
    "--set epochs=5 --set init_policy=data/reacher-combined-teacher/last.pt --set teacher=data/reacher-modular-retry/"
    "last.pt --set teacher_coef=10 --set lr=1e-4 --set best_by=poses --set test_poses=100 --set vector=sync "
    "--out data/reacher-combined-teacher3 --no-progress")
# ... then 300k frames more from that run's best.pt, the same teacher, with missed targets retried at lr 5e-5
# and the auxiliary read-out's weight raised from 10 to 100 (the combined network's limit is seeing its
# target; the read-out trains its pixel features to place it). Validation (seed 10001 / 10002, 300 poses
# each): reacher-combined-teacher3/best.pt 285 / 279, this run's last.pt 292 / 286 (best.pt 285 at 10001);
# the same round at aux_target_coef 10: 289 / 287 (last.pt). Over the 600 poses 578 against 564: more than
# two binomial spreads (about 11 poses at 95 %); on 1,000 poses of seed 10003 (no choice made on it) 951
# against 917
COMBINED_RETRY = (
    "python -m mirrorlab train --env reacher --approach combined --preset tuned --frames 300000 --seed 0 "
    "--set epochs=5 --set init_policy=data/reacher-combined-teacher3/best.pt --set teacher=data/reacher-modular-"
    "retry/last.pt --set teacher_coef=10 --set retry_missed=0.5 --set aux_target_coef=100 --set lr=5e-5 "
    "--set best_by=poses --set test_poses=100 --set vector=sync --out data/reacher-combined-retry-aux100 "
    "--no-progress")

# the combined row since: grafted through a reader of the target (mirrorlab.graft.graft_readout). The reader:
# the combined network's three convolutions and a linear read-out, trained to read the target's key points
# from the target image alone on the understanding dataset (runs/reacher-dataset, remade by the dataset
# command in the README); its best.pt is epoch 3 (7.4 mm elbow, 15.0 mm hand; epoch 4 diverged)
TARGET_READER = (
    "python -m mirrorlab understand --dataset runs/reacher-dataset --network target-pixels --epochs 4 --batch 256 "
    "--lr 5e-4 --seed 0 --out data/reacher-target-reader --no-progress")
# The combined row from grafting until the longer horizon (below), still shipped. It starts as the modular
# rows' policy acting on the reader's guess (before any PPO: 994 of
# 1,000 poses of seed 10010, the modular rows 993 there, the chain above 937), then 200k frames of PPO at lr
# 5e-5, missed targets retried, the modular policy as teacher (teacher_coef 1), the read-out kept by the
# auxiliary loss (the preset's weight 10). Validation (seed 10001, 300 poses): 300 (best.pt and last.pt the
# same weights); without the teacher 297 (not shipped). On 1,000 poses: 995 (seed 10011; without the teacher
# 983; the modular rows 994) and 990 (seed 10012; the graft before any PPO 993): PPO kept it where the graft
# put it
COMBINED_GRAFTED = (
    "python -m mirrorlab train --env reacher --approach combined --preset tuned --frames 200000 --seed 0 "
    "--set epochs=5 --set init_policy=data/reacher-modular-retry/last.pt --set init_pixels=data/reacher-target-"
    "reader/best.pt --set retry_missed=0.5 --set lr=5e-5 --set best_by=poses --set test_poses=100 --set "
    "vector=sync --set teacher=data/reacher-modular-retry/last.pt --set teacher_coef=1 --out "
    "data/reacher-combined-grafted --no-progress")

# the pixel rows since: the same two grafts, from the modular rows' longer-horizon policy (MODULAR_GAMMA99) and
# with it as teacher, trained at its gamma 0.99 (the grafted critic learned that discount); otherwise the
# commands above. Each row evaluates its best.pt. On 1,000 poses each of seeds 10013 and 10014 (chosen there;
# seed 2026 never looked at), semi-modular, ground truth / understanding: 998 / 999 and 997 / 995, against
# 998 / 995 and 996 / 991 for reacher-semi-modular-grafted; combined: 997 and 998 against 990 and 991 for
# reacher-combined-grafted. On seed 10015, where nothing was chosen: semi-modular 998 / 997 against 997 / 994,
# combined 992 against 993 (its gain on the choosing seeds did not carry over)
SEMI_MODULAR_GAMMA99 = (
    "python -m mirrorlab train --env reacher --approach semi-modular --preset tuned --frames 200000 --seed 0 "
    "--set epochs=5 --set init_policy=data/reacher-modular-gamma99/last.pt --set gamma=0.99 --set retry_missed=0.5 "
    "--set lr=5e-5 --set best_by=poses --set test_poses=100 --set vector=sync --no-progress --set "
    "teacher=data/reacher-modular-gamma99/last.pt --set teacher_coef=1 --out data/reacher-semi-modular-gamma99")
COMBINED_GAMMA99 = (
    "python -m mirrorlab train --env reacher --approach combined --preset tuned --frames 200000 --seed 0 "
    "--set epochs=5 --set init_policy=data/reacher-modular-gamma99/last.pt --set init_pixels=data/reacher-target-"
    "reader/best.pt --set gamma=0.99 --set retry_missed=0.5 --set lr=5e-5 --set best_by=poses --set test_poses=100 "
    "--set vector=sync --set teacher=data/reacher-modular-gamma99/last.pt --set teacher_coef=1 --out "
    "data/reacher-combined-gamma99 --no-progress")

TABLE_8 = [
    Experiment(
        name="reacher-modular", title="Reacher, modular, ground-truth target states",
        env="reacher", approach="modular", targets="ground-truth", run="reacher-modular-gamma99",
        checkpoint="last.pt", thesis_reached=119, thesis_attempted=123, thesis_percent=96.7, train=MODULAR_GAMMA99,
    ),
    Experiment(
        name="reacher-modular-understand", title="Reacher, modular, understanding-predicted targets",
        env="reacher", approach="modular", targets="understand", run="reacher-modular-gamma99",
        checkpoint="last.pt", thesis_reached=115, thesis_attempted=121, thesis_percent=95.0, train=MODULAR_GAMMA99,
    ),
    Experiment(
        name="reacher-semi-modular", title="Reacher, semi-modular, ground truth",
        env="reacher", approach="semi-modular", targets="ground-truth", run="reacher-semi-modular-gamma99",
        thesis_reached=94, thesis_attempted=98, thesis_percent=95.9, train=SEMI_MODULAR_GAMMA99,
    ),
    Experiment(
        name="reacher-semi-modular-understand", title="Reacher, semi-modular, understanding",
        env="reacher", approach="semi-modular", targets="understand", run="reacher-semi-modular-gamma99",
        thesis_reached=86, thesis_attempted=91, thesis_percent=94.5, train=SEMI_MODULAR_GAMMA99,
    ),
    Experiment(
        name="reacher-combined", title="Reacher, combined",
        env="reacher", approach="combined", targets="ground-truth", run="reacher-combined-gamma99",
        thesis_reached=85, thesis_attempted=95, thesis_percent=89.5, train=COMBINED_GAMMA99,
    ),
]
"""Table 8's rows"""



def _humanoid(name: str, title: str, reward: str) -> Experiment:
    return Experiment(
        name=name, title=f"Humanoid, modular, ground truth ({title})", env="humanoid", approach="modular",
        targets="ground-truth", thesis_reached=0, thesis_attempted=34, thesis_percent=0.0,
        train=f"python -m mirrorlab train --env humanoid --approach modular --preset tuned --frames 1000000 "
              f"--seed 0 --reward {reward} --set vector=sync --out data/{name}",
    )


# the humanoid taught by a privileged teacher (learning by cheating): data/humanoid-joints-teacher, the
# same body with joint angles for state and target (train --features joint_angles, 1M frames; 100/100
# test poses in joint space), kickstarts the thesis's key-point network from scratch through the
# privileged observation keys; at test time the student alone acts, on key points. Validation (300 poses,
# seed 10001): humanoid-velocity 284, this run 291 (best.pt and last.pt alike); the same teacher
# fine-tuning humanoid-velocity/best.pt for 1M frames at lr 1e-4: 287 (best.pt) / 290 (last.pt); this run
# fine-tuned 500k frames more at lr 1e-4 with the teacher: 293 / 294, within noise, not adopted
HUMANOID_TEACHER = (
    "python -m mirrorlab train --env humanoid --approach modular --preset tuned --frames 1000000 --seed 0 "
    "--reward velocity --set teacher=data/humanoid-joints-teacher/best.pt --set teacher_coef=10 "
    "--set best_by=poses --set test_poses=100 --set vector=sync --out data/humanoid-teacher-scratch --no-progress")
HUMANOID_JOINT_TEACHER = (
    "python -m mirrorlab train --env humanoid --approach modular --preset tuned --frames 1000000 --seed 0 "
    "--reward velocity --features joint_angles --set best_by=poses --set test_poses=100 --set vector=sync "
    "--out data/humanoid-joints-teacher --no-progress")
"""the teacher behind :data:`HUMANOID_TEACHER` (not a Table 8 row: its targets are joint angles)"""

TABLE_8 += [
    Experiment(
        name="humanoid-teacher", title="Humanoid, modular, ground truth (velocity reward, joint-space teacher)",
        env="humanoid", approach="modular", targets="ground-truth", run="humanoid-teacher-scratch",
        thesis_reached=0, thesis_attempted=34, thesis_percent=0.0, train=HUMANOID_TEACHER,
    ),
    _humanoid("humanoid-velocity", "velocity reward", "velocity"),
    _humanoid("humanoid-modular", "velocity reward with movement cost", "velocity-costs"),
    _humanoid("humanoid-absolute", "absolute reward", "absolute"),
]


@dataclass(frozen=True)
class RewardRun:
    """One of Table 7's rows: the reacher trained with one reward function.

    The thesis compared its three rewards by watching videos (Table 7 lists the
    links); mirrorlab trains each with the same command but for ``--reward``
    and measures them by pose evaluation."""

    name: str
    """the run folder under data/"""
    reward: str
    thesis_verdict: str
    train: str


TABLE_7 = [
    RewardRun("reacher-absolute", "absolute", "video only", _train("modular", "--reward absolute ", "absolute")),
    RewardRun("reacher-modular", "velocity", "chosen: the most useful in the videos", _train("modular")),
    RewardRun("reacher-velocity-costs", "velocity-costs", "video only",
              _train("modular", "--reward velocity-costs ", "velocity-costs")),
]
"""Table 7 measured: the three reward functions on the reacher (the velocity row is Table 8's modular run)"""


@dataclass(frozen=True)
class PepperRun:
    """One of Table 6's Pepper runs: a reward and a target, trained, then tested on the hurray pose."""

    name: str
    """the run folder under data/"""
    title: str
    reward: str
    targets: str
    """"hurray" (the static pose) or "visited" (random poses)"""
    thesis_frames: int
    thesis_hours: float
    thesis_outcome: str
    train: str
    checkpoint: str = "best.pt"
    """which of the run's checkpoints the row evaluates (see :data:`CHECKPOINT_NOTE`)"""


def _pepper(name: str, reward: str, targets: str, frames: int) -> str:
    return (f"python -m mirrorlab train --env pepper --approach modular --preset tuned --frames {frames} "
            f"--seed 0 --reward {reward} --targets {targets} --set vector=sync --out data/{name}")


TABLE_6 = [
    PepperRun("pepper-absolute-hurray", "run 0: absolute reward, static hurray target", "absolute", "hurray",
              300_000, 6.5, "not reported as reached", _pepper("pepper-absolute-hurray", "absolute", "hurray", 300_000)),
    PepperRun("pepper-velocity-hurray", "run 1: velocity reward, static hurray target", "velocity", "hurray",
              550_000, 11.5, "reached approximately, oscillating",
              _pepper("pepper-velocity-hurray", "velocity", "hurray", 550_000)),
    PepperRun("pepper-velocity-random", "run 2: velocity reward, random targets", "velocity", "visited",
              800_000, 16.0, "never reached; hovered at a potential of about 1",
              _pepper("pepper-velocity-random", "velocity", "visited", 1_000_000)),
    # run 2 once more from scratch, with the action mean made zero at the target (PPOConfig.zero_at_target):
    # the misses above sat still 0.03-0.1 rad off their targets, where the network's mean crossed zero
    PepperRun("pepper-zero-at-target-scratch", "run 2 with the mean zero at the target", "velocity", "visited",
              800_000, 16.0, "never reached; hovered at a potential of about 1",
              "python -m mirrorlab train --env pepper --approach modular --preset tuned --frames 1000000 --seed 0 "
              "--reward velocity --targets visited --set zero_at_target=true --set best_by=poses "
              "--set test_poses=100 --set vector=sync --out data/pepper-zero-at-target-scratch --no-progress"),
]
"""Table 6 redone in simulation (the thesis ran Choregraphe's virtual Pepper, one robot, no parallelism): the
thesis's three runs and mirrorlab's random-pose run. The fine-tune chains on run 2 that came before that run are
in docs/experiments.md ("Pepper")"""

UNDERSTANDING = {
    "reacher": "python -m mirrorlab dataset --env reacher --train 200000 --val 100000 --seed 0 "
               "--out runs/reacher-dataset && python -m mirrorlab understand --dataset runs/reacher-dataset "
               "--epochs 12 --seed 0 --out data/reacher-understanding",
}
"""the commands behind each shipped understanding network (data/<env>-understanding)"""

TABLE_5 = [
    # (network, approach or "understanding", env, thesis parameter count)
    ("Reacher coordination (modular)", "modular", "reacher", 69_379),
    ("Reacher semi-modular", "semi-modular", "reacher", 265_507),
    ("Reacher combined", "combined", "reacher", 264_483),
    ("Reacher understanding", "understanding", "reacher", 243_204),
    ("Humanoid coordination (modular)", "modular", "humanoid", 75_527),
    ("Pepper coordination (modular)", "modular", "pepper", 78_605),
]
"""Table 5's rows"""
