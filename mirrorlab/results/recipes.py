"""Recipes: how every result is made, from scratch, as plain data.

A :class:`Recipe` is one result (a policy, an understanding network) and the
stages that make it. A :class:`Stage` is one call of a mirrorlab command
(``train``, ``dataset`` or ``understand``) with its settings. A stage may use
what another stage made, of its own recipe or of another: a dataset, a
teacher, a policy to graft from. Those uses are written as references,

- ``"dataset"``: the folder of this recipe's stage ``dataset``;
- ``"policy/last.pt"``: a file in it;
- ``"reacher-modular/policy/last.pt"``: a file of another recipe's stage,

and :func:`plan` resolves them to the run folders of one training seed:
``RUNS/<recipe>/seed<k>/<stage>/``. Every stage starts from nothing but its
settings and its inputs; no stage and no checkpoint is chosen by looking at a
result. A recipe's result is one fixed file of its last stage
(:attr:`Recipe.checkpoint`): ``best.pt`` is picked during training by the
periodic pose test (seed 10000 of the test pool, never a reported seed), and
``last.pt`` is the end of training.

``python -m mirrorlab reproduce --retrain`` runs the stages in dependency
order (:mod:`mirrorlab.results.retrain`).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

from mirrorlab.core.errors import MirrorlabError, unknown_name
from mirrorlab.core.paths import DATA
from mirrorlab.envs.moving import MOVING_SCHEDULE

COMMANDS = ("train", "dataset", "understand")
"""what a stage can run (the functions behind the CLI commands of the same names)"""
SEEDS = (0, 1, 2)
"""the training seeds of the headline recipes"""


@dataclass(frozen=True)
class Stage:
    """One command of a recipe, with its settings and the outputs of other stages it uses."""

    name: str
    """its folder in the recipe's run (``policy``, ``teacher``, ``dataset``...)"""
    command: str
    """one of :data:`COMMANDS`"""
    settings: dict
    """keyword arguments of the command's function; ``train``'s PPO settings go in ``overrides``.
    The seed is not here: it is the plan's"""
    inputs: dict = field(default_factory=dict)
    """setting name -> reference (see the module docstring); ``train``'s ``init_policy``,
    ``init_pixels`` and ``teacher`` go into its ``overrides``"""


@dataclass(frozen=True)
class Recipe:
    """One result and the stages that make it, in order (a stage may use only those before it)."""

    name: str
    """the result's name: its folder under runs/ and, shipped, under data/"""
    stages: tuple[Stage, ...]
    checkpoint: str = "best.pt"
    """the result: this file of the last stage"""
    seeds: tuple[int, ...] = SEEDS
    """the training seeds it is made on"""
    about: str = ""
    """one line: what it is and why it is made this way"""
    also_ships: tuple[str, ...] = ()
    """files of its other stages that ``--ship`` puts into ``data/<recipe>/<stage>/`` too ("teacher/best.pt"):
    the ones a chapter or a test reads besides the result"""
    trained_on: bool = False
    """a chapter or a test trains on from its shipped seed 0 (grafts, fine-tunes), so that one keeps its critic.
    Every other shipped policy goes without it (:func:`mirrorlab.learning.policies.evaluation_only`): evaluating
    and teaching read no critic, and recipes train on from runs/, never from data/. A lighter clone."""

    @property
    def result(self) -> Stage:
        return self.stages[-1]


# --- the recipes --------------------------------------------------------------------------------------------

def _train(env: str, frames: int, approach: str = "modular", reward: str = "velocity", targets: str = "visited",
           features: str | None = None, body: str | None = None, **overrides) -> dict:
    """``train``'s settings: the tuned preset, one process (``vector=sync``: stepping the envs in the
    training process keeps a stage on the one core its job was given); ``body``: the torso's, "dance" for its
    dance body."""
    settings = {"env": env, "approach": approach, "preset": "tuned", "frames": frames, "reward": reward,
                "targets": targets, "overrides": {"vector": "sync", **overrides}}
    if features:
        settings["features"] = features
    if body:
        settings["body"] = body
    return settings


# what the fine-tune chains found for the reacher, in one run: 200-frame training episodes (a target not
# reached in time counts as missed) with missed targets retried, and a longer horizon (gamma 0.99)
REACHER_POLICY = dict(gamma=0.99, train_episode_frames=200, retry_missed=0.8)
# the pixel networks grow from the modular policy (mirrorlab.training.graft) and are kickstarted by it
PIXEL_FINETUNE = dict(epochs=5, gamma=0.99, retry_missed=0.5, lr=5e-5, teacher_coef=1.0, best_by="poses",
                      test_poses=100)
# 100k frames: the pixel rows' periodic test is at its top long before, and twice the frames reached about as many
# poses
# (docs/experiments.md, "The recipes' settings")
PIXEL_FRAMES = 100_000

# the understanding networks' schedule: minibatches of 256 and the learning rate annealed from 1e-3 to 0 over 3
# epochs, which reads the pictures more closely than the thesis's (minibatches of 1024, 3e-4 throughout) for a
# quarter of its CPU (docs/decisions.md, "The understanding networks' schedule"; docs/experiments.md, "The
# recipes' settings")
UNDERSTANDING_SCHEDULE = {"epochs": 3, "batch": 256, "lr": 1e-3, "anneal": True}

REACHER_UNDERSTANDING = Recipe(
    "reacher-understanding",
    (Stage("dataset", "dataset", {"env": "reacher", "train": 200_000, "val": 100_000, "workers": 1}),
     Stage("network", "understand", UNDERSTANDING_SCHEDULE, {"dataset": "dataset"})),
    about="the understanding network: the agent's own pictures and poses (thesis 3.7), 3 annealed epochs")
REACHER_TARGET_READER = Recipe(
    "reacher-target-reader",
    (Stage("reader", "understand", {"network": "target-pixels", "epochs": 3, "batch": 256, "lr": 5e-4},
           {"dataset": "reacher-understanding/dataset"}),),
    about="the combined network's convolutions and a read-out of the target pose, for its graft")
# Table 8's modular policy is kickstarted on every frame by the reacher's own controller (teacher=computed-torque,
# mirrorlab.training.kickstart.ArmatureTeacher: the action that puts each joint on the target's angle within the frame, read
# from the privileged joint angles in training only; the policy acts on the state alone): taught so, it reaches
# more poses in half the frames than the reward alone (docs/experiments.md, "The recipes' settings")
REACHER_MODULAR = Recipe(
    "reacher-modular",
    (Stage("policy", "train", _train("reacher", 1_000_000, **REACHER_POLICY, teacher="computed-torque",
                                     teacher_coef=10.0)),),
    checkpoint="last.pt", trained_on=True,  # chapter 10 and the tests graft the pixel networks from it
    about="Table 8's modular rows (ground truth and understanding): kickstarted by the reacher's controller")
REACHER_SEMI_MODULAR = Recipe(
    "reacher-semi-modular",
    (Stage("policy", "train", _train("reacher", PIXEL_FRAMES, "semi-modular", **PIXEL_FINETUNE),
           {"init_policy": "reacher-modular/policy/last.pt", "teacher": "reacher-modular/policy/last.pt"}),),
    trained_on=True,  # a test fine-tunes from it
    about="Table 8's semi-modular rows: the modular policy grafted in, its pixel columns zero, then PPO")
REACHER_COMBINED = Recipe(
    "reacher-combined",
    (Stage("policy", "train", _train("reacher", PIXEL_FRAMES, "combined", **PIXEL_FINETUNE),
           {"init_policy": "reacher-modular/policy/last.pt", "init_pixels": "reacher-target-reader/reader/best.pt",
            "teacher": "reacher-modular/policy/last.pt"}),),
    trained_on=True,  # a test starts a run from it
    about="Table 8's combined row: the modular policy acting on the target reader's guess, then PPO")
# the tracking network grown from the modular policy (its target-velocity columns zero, mirrorlab.training.graft), then
# PPO on moving targets: every episode a train-pool sequence at a rate drawn from MOVING_SCHEDULE (still to a
# new pose every frame); full 300-frame episodes, no retries (a still-target curriculum). The reward is
# velocity-distance: on a moving target the velocity reward pays a follower k frames behind as much as a tracker
# (mirrorlab.envs.rewards), so it cannot teach the lag away (docs/experiments.md, "The recipes' settings")
REACHER_TRACKING_SETTINGS = dict(lr=1e-4, gamma=0.99, moving=MOVING_SCHEDULE)
# the reacher's tracker is the residual tracking network (approach tracking-residual,
# mirrorlab.learning.networks.ResidualTrackingNet): the modular policy, frozen, plus a correction that a still target's zero
# velocity cancels, so its still-pose count is the modular policy's by construction. Kickstarted on every frame by
# the reacher's own controller (teacher=computed-torque, mirrorlab.training.kickstart.ArmatureTeacher: the action that puts
# each joint on the target's angle within the frame), on moving episodes only (still ones teach the correction
# nothing): the controller teaches it to follow, and the frozen part keeps the still poses that one network of
# shared weights, taught so, forgets (docs/experiments.md, "The recipes' settings")
RESIDUAL_MOVING = tuple(n for n in MOVING_SCHEDULE if n != float("inf"))
REACHER_TRACKING = Recipe(
    "reacher-tracking",
    (Stage("policy", "train", _train("reacher", 1_000_000, "tracking-residual", reward="velocity-distance",
                                     lr=3e-4, gamma=0.99, moving=RESIDUAL_MOVING, teacher="computed-torque",
                                     teacher_coef=10.0),
           {"init_policy": "reacher-modular/policy/last.pt"}),),
    checkpoint="last.pt", seeds=(0,),
    about="Table 10's tracking rows: the modular policy, frozen, plus a correction that reads the target's "
          "velocity, trained on moving targets, kickstarted by the reacher's controller")
# the humanoid's tracking network: the same graft from the humanoid row's policy, kickstarted on every frame by the
# torso's computed-torque controller (teacher=computed-torque, mirrorlab.training.kickstart.ComputedTorqueTeacher: its own
# model's inverse dynamics, reading the body's joint angles and the target's), which is under 0.1 on every frame of
# the random movement at n = 1 (mirrorlab.dance.ceiling.torso_tracking_ceiling): it teaches the torso to follow in
# far fewer frames than the key-point policy on still frames did (docs/experiments.md, "The recipes' settings")
HUMANOID_TRACKING = Recipe(
    "humanoid-tracking",
    (Stage("policy", "train", _train("humanoid", 500_000, "tracking", reward="velocity-distance",
                                     **REACHER_TRACKING_SETTINGS, teacher="computed-torque", teacher_coef=10.0),
           {"init_policy": "humanoid-modular/policy/best.pt"}),),
    checkpoint="last.pt", seeds=(0,),
    about="Table 10's humanoid tracking row: the humanoid row's policy grown to read the target's velocity, trained "
          "on moving targets, kickstarted by the torso's computed-torque controller")
# the dance's tracker: the dance's torso (body=dance, 64 N m), the tracking network from scratch on joint angles,
# kickstarted on every frame by that body's computed-torque controller aiming a frame ahead (teacher_lead), on moving
# targets of its random movement and of synthetic motion at a dance's speed, never a clip. Synthetic motion halves
# the error on dance_a, joint angles halve it again (on key points the network does not copy its teacher near the
# shoulder's limits), and a teacher weight of 100 takes a fifth off that (docs/experiments.md, "The dance's tracker")
DANCE_TRACKERS = tuple(Recipe(
    name, (Stage("policy", "train", _train("humanoid", 500_000, "tracking", reward="velocity-distance",
                                           features="joint_angles", body=body, lr=3e-4, gamma=0.99, moving=MOVING_SCHEDULE,
                                           train_sequences="train+synthetic", teacher="computed-torque",
                                           teacher_coef=100.0, teacher_lead=1.0)),),
    checkpoint="last.pt", seeds=(0,),
    about=f"the dance's tracker on {whose}, on joint angles: trained on random and synthetic motion at a dance's "
          "speed, kickstarted by that body's computed-torque controller aiming a frame ahead")
    for name, body, whose in (("humanoid-dance-tracking", "dance", "the dance's torso (64 N m)"),
                              ("humanoid-thesis-dance-tracking", None, "the thesis's torso (16 N m)")))
# Pepper's tracker: its still-target policy points the right way but closes a gap about ten times too slowly to
# be at a target moving every frame (position control reaches a commanded angle within the frame, so a gain-1
# controller is). So it is the reacher's design: the residual tracking network holding pepper-random's policy
# (frozen, the mean still zero at the target), kickstarted on every frame by that gain-1 controller
# (teacher=computed-torque on Pepper, mirrorlab.training.kickstart.ProportionalTeacher), moving episodes only: its
# still poses are its start's by construction, which a tracker grown with a larger action mean did not keep
# (docs/experiments.md, "The recipes' settings")
PEPPER_TRACKING = Recipe(
    "pepper-tracking",
    (Stage("policy", "train", _train("pepper", 100_000, "tracking-residual", reward="velocity-distance",
                                     zero_at_target=True, lr=3e-4, moving=RESIDUAL_MOVING, teacher="computed-torque",
                                     teacher_coef=10.0),
           {"init_policy": "pepper-random/policy/best.pt"}),),
    checkpoint="last.pt", seeds=(0,),
    about="Table 10's Pepper tracking row: the random-pose policy, frozen, plus a correction that reads the "
          "target's velocity, trained on moving targets, kickstarted by Pepper's gain-1 controller")
# the humanoid row: the key-point policy from scratch, kickstarted on every frame by the torso's computed-torque
# controller (teacher=computed-torque, mirrorlab.training.kickstart.ComputedTorqueTeacher: its own model's inverse dynamics,
# reading the privileged joint angles of the body and the target), which walks around the joint limits where the
# key-point reward alone leads into dead ends: one stage, with nothing to train first, as good as a teacher learned
# in joint space (docs/experiments.md, "The recipes' settings")
HUMANOID_TAUGHT = Recipe(
    "humanoid-modular",
    (Stage("policy", "train", _train("humanoid", 1_000_000, teacher="computed-torque", teacher_coef=10.0,
                                     best_by="poses", test_poses=100)),),
    about="Table 8's humanoid row: the key-point policy kickstarted by the torso's computed-torque controller "
          "(learning by cheating: the teacher reads joint angles and the body's model)")
# 150k frames: the periodic test reads every pose from its first test on, so more frames buy nothing
# (docs/experiments.md, "The recipes' settings")
PEPPER_RANDOM = Recipe(
    "pepper-random",
    (Stage("policy", "train", _train("pepper", 150_000, zero_at_target=True, best_by="poses", test_poses=100)),),
    trained_on=True,  # a test grows a tracker from it
    about="Pepper on random poses: the action mean made zero at the target")


def _reward(name: str, env: str, reward: str, frames: int, about: str, **overrides) -> Recipe:
    return Recipe(name, (Stage("policy", "train", _train(env, frames, reward=reward, **overrides)),), seeds=(0,),
                  about=about)


# the humanoid's reward comparison runs 500k frames, where its counts are those of 1M; Table 7 keeps its 2M, as the
# reacher's velocity run reaches fewer poses at 1M (docs/experiments.md, "The recipes' settings")
HUMANOID_REWARDS = tuple(
    _reward(f"humanoid-{reward}", "humanoid", reward, 500_000, f"the humanoid's reward comparison: {reward}")
    for reward in ("velocity", "velocity-costs", "absolute"))
REACHER_REWARDS = tuple(
    _reward(f"reacher-{reward}", "reacher", reward, 2_000_000, f"Table 7: the modular recipe's settings, untaught, "
            f"with the {reward} reward", **REACHER_POLICY) for reward in ("velocity", "absolute", "velocity-costs"))
"""Table 7's rows: the reward alone decides, so no teacher (Table 8's modular policy is taught by a controller)"""
# the velocity run is also where Table 8's reward-alone modular policy starts, on each of its three training seeds
REACHER_REWARDS = tuple(replace(r, seeds=SEEDS) if r.name == "reacher-velocity" else r for r in REACHER_REWARDS)
PEPPER_THESIS = (
    Recipe("pepper-run0", (Stage("policy", "train", _train("pepper", 300_000, reward="absolute", targets="hurray")),),
           seeds=(0,), about="Table 6, run 0: the static hurray target, absolute reward, the thesis's frames"),
    Recipe("pepper-run1", (Stage("policy", "train", _train("pepper", 550_000, targets="hurray")),), seeds=(0,),
           about="Table 6, run 1: the static hurray target, velocity reward, the thesis's frames"),
    Recipe("pepper-run2", (Stage("policy", "train", _train("pepper", 800_000)),), seeds=(0,),
           about="Table 6, run 2: random targets, velocity reward, the thesis's frames"),
)

# the dance's understanding networks: pictures of the human in the agent's mirror, mimicking the poses the agent
# visits under random movement (never a clip), labelled with the pose the human shows, retargeted
def _human_understanding(agent: str, body: str) -> Recipe:
    return Recipe(
        f"{agent}-human-understanding",
        (Stage("dataset", "dataset", {"env": agent, "source": "human", "train": 100_000, "val": 20_000,
                                      "workers": 1}),
         Stage("network", "understand", UNDERSTANDING_SCHEDULE, {"dataset": "dataset"})),
        seeds=(0,),
        about=f"the dance's understanding network: the human in {body}'s mirror, in {body}'s own poses")


HUMANOID_HUMAN_UNDERSTANDING = _human_understanding("humanoid", "the humanoid torso")
PEPPER_HUMAN_UNDERSTANDING = _human_understanding("pepper", "Pepper")

# --- the reward alone: Table 8's other column ----------------------------------------------------------------
# the thesis's method: no hand-written controller anywhere in the chain; a teacher or graft is itself learned from
# the reward (mirrorlab.results.provenance checks it). The modular policy grows from Table 7's velocity run (the
# modular recipe's settings, untaught: one run serves both tables), fine-tuned with 150-frame training episodes, so
# that a late arrival counts as missed and comes back: that deadline lifted a reward-alone policy's late arrivals
# (targets behind the arm) on four validation seeds (docs/experiments.md, "Shorter training episodes, 150 frames")
REWARD_ALONE_DEADLINE = dict(REACHER_POLICY, lr=1e-4, train_episode_frames=150, retry_missed=0.5)
REACHER_MODULAR_ALONE = Recipe(
    "reacher-modular-reward-alone",
    (Stage("policy", "train", _train("reacher", 500_000, **REWARD_ALONE_DEADLINE),
           {"init_policy": "reacher-velocity/policy/last.pt"}),),
    checkpoint="last.pt",
    about="Table 8's modular rows by the reward alone: Table 7's velocity run, then 150-frame training episodes")
REACHER_SEMI_MODULAR_ALONE = Recipe(
    "reacher-semi-modular-reward-alone",
    (Stage("policy", "train", _train("reacher", PIXEL_FRAMES, "semi-modular", **PIXEL_FINETUNE),
           {"init_policy": "reacher-modular-reward-alone/policy/last.pt",
            "teacher": "reacher-modular-reward-alone/policy/last.pt"}),),
    about="Table 8's semi-modular rows by the reward alone: grafted from and taught by the reward-alone modular policy")
REACHER_COMBINED_ALONE = Recipe(
    "reacher-combined-reward-alone",
    (Stage("policy", "train", _train("reacher", PIXEL_FRAMES, "combined", **PIXEL_FINETUNE),
           {"init_policy": "reacher-modular-reward-alone/policy/last.pt",
            "init_pixels": "reacher-target-reader/reader/best.pt",
            "teacher": "reacher-modular-reward-alone/policy/last.pt"}),),
    about="Table 8's combined row by the reward alone: the reward-alone modular policy on the target reader's guess")
# the humanoid by the reward alone: the two stages the humanoid row had before the torso's controller taught it. A
# teacher learned from the reward in joint space (its state and target as joint angles, the potential in radians:
# the reward alone finds every pose there), then the key-point policy kickstarted by it on every frame: the
# key-point reward alone leads into dead ends near the joint limits (93 of 100 test poses, `humanoid-velocity`),
# taught so it reached 875 of 900 validation poses on seeds 0-2 (docs/experiments.md, "The joint-space teacher's row")
HUMANOID_ALONE = Recipe(
    "humanoid-modular-reward-alone",
    (Stage("teacher", "train", _train("humanoid", 1_000_000, features="joint_angles", best_by="poses",
                                      test_poses=100)),
     Stage("policy", "train", _train("humanoid", 1_000_000, teacher_coef=10.0, best_by="poses", test_poses=100),
           {"teacher": "teacher/best.pt"})),
    about="Table 8's humanoid row by the reward alone: a teacher learned in joint space, then the key-point policy "
          "it kickstarts")
REWARD_ALONE = (REACHER_MODULAR_ALONE, REACHER_SEMI_MODULAR_ALONE, REACHER_COMBINED_ALONE, HUMANOID_ALONE)
"""Table 8's reward-alone column (mirrorlab.results.rows.Row.reward_alone names each row's)"""

RECIPES: dict[str, Recipe] = {r.name: r for r in (
    REACHER_UNDERSTANDING, REACHER_TARGET_READER, REACHER_MODULAR, REACHER_SEMI_MODULAR, REACHER_COMBINED,
    REACHER_TRACKING, HUMANOID_TAUGHT, HUMANOID_TRACKING, PEPPER_RANDOM, PEPPER_TRACKING, *HUMANOID_REWARDS, *REACHER_REWARDS, *PEPPER_THESIS,
    HUMANOID_HUMAN_UNDERSTANDING, PEPPER_HUMAN_UNDERSTANDING, *REWARD_ALONE, *DANCE_TRACKERS)}
"""every recipe, by name"""


def shipped(run: str, name: str | None = None) -> Path:
    """A file of a shipped result, by default the checkpoint the tables evaluate: ``shipped("reacher-modular")``
    -> data/reacher-modular/last.pt (the recipe's :attr:`Recipe.checkpoint`), and
    ``shipped("reacher-modular", "log.csv")`` -> its training log."""
    if name is None:
        name = RECIPES[run].checkpoint if run in RECIPES else "best.pt"
    return DATA / run / name


# --- plans: recipes resolved for seeds ------------------------------------------------------------------------

@dataclass(frozen=True)
class Task:
    """One stage of one recipe at one seed, with its inputs resolved to paths."""

    recipe: str
    stage: str
    seed: int
    command: str
    settings: dict
    """the command's keyword arguments, seed and resolved inputs included (``out`` is :attr:`folder`)"""
    needs: tuple[str, ...]
    """the ids of the tasks whose outputs it uses"""
    folder: Path

    @property
    def id(self) -> str:
        return f"{self.recipe}/seed{self.seed}/{self.stage}"

    def spec(self) -> dict:
        """What the task is, as its ``stage.json`` records it (a finished stage with another spec is stale)."""
        return {"recipe": self.recipe, "stage": self.stage, "seed": self.seed, "command": self.command,
                "settings": self.settings}


def parse_ref(ref: str, recipe: str) -> tuple[str, str, str]:
    """(recipe, stage, file) of a reference; the file is "" for the stage's folder."""
    parts = ref.split("/")
    if len(parts) == 1:
        return recipe, parts[0], ""
    if len(parts) == 2:
        # "stage/file" inside this recipe, or "recipe/stage" (a folder of another)
        return (recipe, parts[0], parts[1]) if "." in parts[1] else (parts[0], parts[1], "")
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    raise MirrorlabError(f"recipe {recipe}: reference {ref!r} must be STAGE, STAGE/FILE or RECIPE/STAGE/FILE")


def check_recipes(recipes: dict[str, Recipe] = RECIPES) -> None:
    """Every reference names a known recipe and an earlier stage, every command is known, and a
    recipe's seeds are ones its dependencies are made on; a mistake is a one-line error."""
    for r in recipes.values():
        names = [s.name for s in r.stages]
        if len(set(names)) != len(names):
            raise MirrorlabError(f"recipe {r.name}: two stages share a name ({', '.join(names)})")
        for ref in r.also_ships:
            if ref.count("/") != 1 or ref.split("/")[0] not in names:
                raise MirrorlabError(f"recipe {r.name}: also_ships {ref!r} must be STAGE/FILE of one of its stages "
                                     f"({', '.join(names)})")
        for i, s in enumerate(r.stages):
            if s.command not in COMMANDS:
                raise unknown_name(f"command of {r.name}/{s.name}", s.command, COMMANDS)
            for key, ref in s.inputs.items():
                dep, stage, _ = parse_ref(ref, r.name)
                if dep not in recipes:
                    raise MirrorlabError(f"recipe {r.name}, stage {s.name}: {key} uses unknown recipe {dep!r}")
                if dep == r.name and stage not in names[:i]:
                    raise MirrorlabError(f"recipe {r.name}, stage {s.name}: {key} uses stage {stage!r}, which is "
                                         f"not an earlier stage of the recipe")
                if dep != r.name and stage not in [t.name for t in recipes[dep].stages]:
                    raise MirrorlabError(f"recipe {r.name}, stage {s.name}: {key} uses {dep}/{stage}, which "
                                         f"recipe {dep} does not have")
                missing = set(r.seeds) - set(recipes[dep].seeds)
                if missing:
                    raise MirrorlabError(f"recipe {r.name} is made on seed {min(missing)}, which its dependency "
                                         f"{dep} is not: give them the same seeds")


def dependencies(recipe: Recipe) -> set[str]:
    """The other recipes whose stages ``recipe`` uses."""
    return {parse_ref(ref, recipe.name)[0] for s in recipe.stages for ref in s.inputs.values()} - {recipe.name}


def recipe_frames(recipe: Recipe, with_dependencies: bool = False, recipes: dict[str, Recipe] | None = None) -> int:
    """The frames its ``train`` stages run (the dataset stages' pictures are not frames of training);
    ``with_dependencies``: those of every recipe it builds on too, each counted once."""
    recipes = {**(recipes or RECIPES), recipe.name: recipe}
    names, todo = set(), [recipe.name]
    while todo:  # the recipe and, with dependencies, everything it uses, transitively
        name = todo.pop()
        if name not in names:
            names.add(name)
            if with_dependencies:
                todo += sorted(dependencies(recipes[name]))
    return sum(s.settings.get("frames", 0) for n in names for s in recipes[n].stages if s.command == "train")


def recipe_env(recipe: Recipe) -> str:
    """The agent a recipe's result acts or reads for ("reacher", "humanoid", "pepper")."""
    return recipe.result.settings.get("env") or recipe.stages[0].settings["env"]


def stage_folder(runs: Path, recipe: str, seed: int, stage: str) -> Path:
    return Path(runs) / recipe / f"seed{seed}" / stage


def seeds_of(recipe: Recipe, seeds: int | None) -> tuple[int, ...]:
    """The seeds ``recipe`` is made on when a plan asks for ``seeds`` (None: the recipe's own; N: the
    first N of them, at least seed 0)."""
    if seeds is None:
        return recipe.seeds
    if seeds < 1:
        raise MirrorlabError(f"--seeds {seeds}: give at least 1 (the number of training seeds per recipe)")
    return recipe.seeds[:seeds]


def plan(only: list[str] | None = None, seeds: int | None = None, runs: str | Path = "runs",
         recipes: dict[str, Recipe] = RECIPES, check_inputs: bool = True) -> list[Task]:
    """The tasks that make the recipes ``only`` (default: all) on their seeds, in dependency order.

    A stage of a recipe outside ``only`` that a chosen one uses is not added: it must be
    finished under ``runs`` already, or the plan is a one-line error (add that recipe to ``only``);
    ``check_inputs=False`` plans without looking (to compare a plan with what a shipped result records).
    """
    check_recipes(recipes)
    for name in only or []:
        if name not in recipes:
            raise unknown_name("recipe", name, recipes)
    chosen = [r for r in recipes.values() if only is None or r.name in only]
    order, seen = [], set()

    def visit(r: Recipe) -> None:  # dependencies first (depth first), each once
        if r.name in seen:
            return
        seen.add(r.name)
        for dep in sorted(dependencies(r)):
            if only is None or dep in only:
                visit(recipes[dep])
        order.append(r)

    for r in chosen:
        visit(r)
    runs = Path(runs)
    tasks: list[Task] = []
    planned = set()
    for r in order:
        for seed in seeds_of(r, seeds):
            for s in r.stages:
                settings, needs = {**s.settings, "seed": seed}, []
                overrides = dict(settings.pop("overrides", {}))
                for key, ref in s.inputs.items():
                    dep, stage, file = parse_ref(ref, r.name)
                    folder = stage_folder(runs, dep, seed, stage)
                    dep_id = f"{dep}/seed{seed}/{stage}"
                    if check_inputs and dep_id not in planned and not (folder / "stage.json").exists():
                        raise MirrorlabError(f"recipe {r.name} (seed {seed}) needs {dep_id}, which is neither "
                                             f"finished under {runs}/ nor in the plan: add --only {dep}")
                    if dep_id in planned:
                        needs.append(dep_id)
                    path = str(folder / file) if file else str(folder)
                    if s.command == "train":
                        overrides[key] = path
                    else:
                        settings[key] = path
                if s.command == "train":
                    settings["overrides"] = overrides
                task = Task(r.name, s.name, seed, s.command, settings, tuple(dict.fromkeys(needs)),
                            stage_folder(runs, r.name, seed, s.name))
                tasks.append(task)
                planned.add(task.id)
    # seed by seed (stable, so each seed's tasks keep their dependency order): seed 0's results come first
    return sorted(tasks, key=lambda t: t.seed)


