"""The method registry imports the built-in methods at its first use, not at ``import learning``.

Each test runs in a fresh interpreter: this one has long imported every method.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _run(code: str) -> str:
    res = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=ROOT,
                         capture_output=True, text=True, check=False, timeout=120)
    assert res.returncode == 0, res.stderr
    return res.stdout.strip()


def test_import_learning_leaves_the_methods_and_pandas_until_make_needs_them() -> None:
    """``import learning`` (its records, for the run's writer) imports neither the
    protocol nor any method nor pandas; the first ``make`` imports them and finds each."""
    out = _run("""
        import sys
        import learning, learning.records
        heavy = ("pandas", "numpy.random", "learning.controller", "learning.methods",
                 "learning.baselines", "learning.random_controller")
        print(sorted(m for m in heavy if m in sys.modules))
        learning.make("irc", seed=1)
        print(sorted(m for m in heavy if m in sys.modules), len(learning.method_names()))
    """)
    assert out.splitlines() == [
        "[]",
        "['learning.baselines', 'learning.controller', 'learning.methods', "
        "'learning.random_controller', 'numpy.random', 'pandas'] 13",
    ]


def test_a_registered_class_replaces_the_built_in_of_its_name_whenever_registered() -> None:
    """Registered before the registry's first use, a user's class still wins."""
    out = _run("""
        import learning
        from learning.random_controller import RandomController

        @learning.register
        class Mine(RandomController):
            name = "irc"

        import learning.methods  # registers the built-in irc, if nothing had
        print(learning.method_class("irc") is Mine, learning.method_class("mc").__name__)
    """)
    assert out == "True MC"


def test_a_submodule_is_an_attribute_of_learning_after_a_bare_import() -> None:
    """``import learning`` then ``learning.roughsets`` (or ``learning.methods``) works, as
    when the package imported them all; a name that is neither is an AttributeError."""
    out = _run("""
        import learning
        print(learning.roughsets.__name__, learning.methods.__name__)
        try:
            learning.no_such_thing
        except AttributeError as exc:
            print(exc)
    """)
    assert out.splitlines() == ["learning.roughsets learning.methods",
                                "module 'learning' has no attribute 'no_such_thing'"]
