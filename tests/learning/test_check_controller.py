"""learning.check_controller: each broken rule of the protocol is caught, with its fix."""

from __future__ import annotations

import math
import runpy
import sys
from pathlib import Path

import numpy as np
import pytest

import learning

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "examples"))
from greedy_controller import Greedy  # noqa: E402  (the example of docs/controllers.md)


class Broken(Greedy):
    """The example controller with one rule broken per subclass below."""


class OutOfSet(Broken):
    def act(self, state, actions, *, explore=True):
        super().act(state, actions, explore=explore)
        return "fly"


class NoKeywords(Broken):
    def observe(self, state, action, reward, next_state):  # no pc/t/extra
        super().observe(state, action, reward, next_state)


class NoRecord(Broken):
    def observe(self, state, action, reward, next_state, *, pc=None, t=None, extra=None):
        pass


class ReturnsFrame(Broken):
    def end_episode(self):
        return self.ethogram.finish().to_pandas()


class DrawsWhenGreedy(Broken):
    def act(self, state, actions, *, explore=True):
        if not explore:
            self.rng.random()
        return super().act(state, actions, explore=explore)


class ForgetsPendingStep(Broken):
    def act(self, state, actions, *, explore=True):
        self.offered = tuple(actions)  # overwritten by a greedy query too
        return super().act(state, actions, explore=explore)


class WrongChosen(Broken):
    def observe(self, state, action, reward, next_state, *, pc=None, t=None, extra=None):
        wrong = (self.offered.index(action) + 1) % len(self.offered)  # the next one of A(s)
        self.ethogram.record(t, state, pc, self.offered, wrong, [0.0] * len(self.offered),
                             None, reward, math.nan, extra)


class ForgetsKnowledge(Broken):
    knowledge_fields = ("n",)


class DropsExtra(Broken):
    def observe(self, state, action, reward, next_state, *, pc=None, t=None, extra=None):
        super().observe(state, action, reward, next_state, pc=pc, t=t)


@pytest.mark.parametrize(("cls", "message"), [
    (OutOfSet, r"act: act\(.*\) returned 'fly', which is not one of the available actions"),
    (NoKeywords, r"observe: .*TypeError.*Fix: define `def observe\(self, state, action"),
    (NoRecord, r"end_episode: the ethogram is empty after 25 steps"),
    (ReturnsFrame, r"end_episode: end_episode\(\) returned DataFrame, not a learning.Ethogram"),
    (DrawsWhenGreedy, r"explore=False: act\(..., explore=False\) drew random numbers"),
    (ForgetsPendingStep, r"observe: observe\(.*\) raised ValueError.*explore=False"),
    (WrongChosen, r"end_episode: the rows marked d = 1 are not the actions taken"),
    (ForgetsKnowledge, r"copy: the copy acts differently .*Fix: list every learned attribute"),
    (DropsExtra, r"end_episode: the `extra` columns given to observe\(\) are missing"),
], ids=lambda v: v.__name__ if isinstance(v, type) else "")
def test_each_broken_rule_is_named_with_a_fix(cls, message):
    """The first broken rule raises ControllerCheckError: what is wrong and the fix."""
    with pytest.raises(learning.ControllerCheckError, match=message) as info:
        learning.check_controller(cls(rng=np.random.default_rng(0)))
    assert "Fix: " in str(info.value)


def test_not_a_controller():
    """Anything but a learning.Controller is refused, saying to subclass it."""
    with pytest.raises(learning.ControllerCheckError, match="subclass learning.Controller"):
        learning.check_controller(object())


def test_the_documented_example_passes_and_runs_as_a_script(capsys):
    """examples/greedy_controller.py keeps the protocol (it runs the checker itself)."""
    runpy.run_path(str(ROOT / "examples" / "greedy_controller.py"), run_name="__main__")
    assert "keeps the Controller protocol" in capsys.readouterr().out


def test_docs_show_the_example_verbatim():
    """docs/controllers.md shows the tested file, not a copy that could drift."""
    code = (ROOT / "examples" / "greedy_controller.py").read_text()
    assert f"```python\n{code}```" in (ROOT / "docs" / "controllers.md").read_text()


def test_class_body_is_thirty_lines():
    """docs/controllers.md promises a controller in 30 lines."""
    code = (ROOT / "examples" / "greedy_controller.py").read_text().splitlines()
    start = next(i for i, line in enumerate(code) if line.startswith("class Greedy"))
    end = next(i for i, line in enumerate(code) if line.startswith("if __name__"))
    assert len([line for line in code[start:end] if line.strip()]) <= 30


def test_make_resolves_module_class_and_params():
    """learning.make builds a module:Class with validated parameters."""
    ctl = learning.make("greedy_controller:Greedy", epsilon=0.2, seed=0)
    assert isinstance(ctl, Greedy) and ctl.params.epsilon == 0.2
    with pytest.raises(learning.ParameterError, match="'epsilon' must be a number"):
        learning.make("greedy_controller:Greedy", epsilon="fast")
    with pytest.raises(learning.UnknownMethodError,
                       match="expected a subclass of learning.Controller"):
        learning.make("greedy_controller:math")
    with pytest.raises(learning.UnknownMethodError, match="cannot import module 'nowhere'"):
        learning.make("nowhere:Greedy")


def test_checkpoint_of_a_user_class_names_it_by_module_and_class(tmp_path):
    """save/load of a user's controller finds the class again by module:Class."""
    ctl = learning.make("greedy_controller:Greedy", seed=0)
    learning.check_controller(ctl)
    ctl.save(tmp_path / "c.ckpt")
    back = learning.Controller.load(tmp_path / "c.ckpt", rng=np.random.default_rng(0))
    assert type(back) is Greedy and back.knowledge() == ctl.knowledge()
