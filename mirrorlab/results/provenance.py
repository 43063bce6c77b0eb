"""How a result was made: the hand-written controllers in a recipe's chain, named wherever the result is shown.

A recipe's stage may be kickstarted by its body's controller (``teacher=computed-torque``,
:mod:`mirrorlab.training.kickstart`): a hand-written solution that knows the body, which the thesis's method, the
reward alone, does not have. A stage that starts from another recipe's result (``init_policy``, ``init_pixels``,
a learned ``teacher``) inherits whatever helped make that one. :func:`controller_help` walks the chain, and
:func:`named` puts the controller into a row's title, so that no table shows a controller's help unnamed.
"""
from __future__ import annotations

from mirrorlab.results.recipes import RECIPES

CONTROLLERS = {"reacher": "the reacher's one-frame controller",
               "humanoid": "the torso's computed-torque controller",
               "pepper": "Pepper's gain-1 controller"}
"""each agent's hand-written controller, as ``teacher=computed-torque`` names it for that agent"""


def controller_help(recipe: str, recipes=RECIPES) -> str | None:
    """The controller (:data:`CONTROLLERS`) that taught a stage of ``recipe`` or of a recipe its chain starts from,
    or None: learned from the reward alone (and from networks that were). A recipe that ``recipes`` does not
    hold (a plan of its own) has no chain to walk: None."""
    todo, seen = [recipe] if recipe in recipes else [], {recipe}
    while todo:
        for stage in recipes[todo.pop()].stages:
            if stage.settings.get("overrides", {}).get("teacher") == "computed-torque":
                return CONTROLLERS[stage.settings["env"]]
            for reference in stage.inputs.values():  # "reacher-modular/policy/last.pt": that recipe's result
                other = reference.split("/")[0]
                if other in recipes and other not in seen:
                    seen.add(other)
                    todo.append(other)
    return None


def named(title: str, recipe: str, recipes=RECIPES) -> str:
    """``title`` with the controller that helped make ``recipe``'s result, if one did and the title does not
    already name it: "Reacher, combined (kickstarted by the reacher's one-frame controller)"."""
    helper = controller_help(recipe, recipes)
    if helper is None or "controller" in title:
        return title
    return f"{title} (kickstarted by {helper})"
