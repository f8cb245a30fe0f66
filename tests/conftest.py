"""Shared fixtures: a seeded random generator and the real robot assemblies.

Randomness in the tests is seeded: every test that draws random inputs takes
the function-scoped ``rng`` fixture (a fresh generator with :data:`SEED`, so a
test's inputs do not depend on which tests ran before it), and hypothesis runs
derandomized (the same examples on every run): the ``ci`` profile (default, 25
examples per test) or ``--hypothesis-profile=thorough`` (1000).
"""

from collections.abc import Iterator, Mapping

import numpy as np
import pytest
from hypothesis import settings

import robots

#: Seed of the generator that every test gets from the ``rng`` fixture.
SEED = 20250611

settings.register_profile("deterministic", derandomize=True, deadline=None)
#: Few examples, for the default run (CI); ``--hypothesis-profile=thorough`` draws more.
settings.register_profile("ci", derandomize=True, deadline=None, max_examples=25)
settings.register_profile("thorough", derandomize=True, deadline=None, max_examples=1000)
settings.load_profile("ci")


@pytest.fixture
def rng() -> np.random.Generator:
    """A new ``np.random.Generator`` seeded with :data:`SEED`, one per test."""
    return np.random.default_rng(SEED)


class Assemblies(Mapping[str, robots.Assembly]):
    """The assemblies of ``robots.available()`` by name, each loaded on first use and kept
    (a test of one robot does not pay for loading the humanoid)."""

    def __init__(self, loaded: Mapping[str, robots.Assembly] | None = None) -> None:
        self._loaded: dict[str, robots.Assembly] = dict(loaded or {})

    def __getitem__(self, name: str) -> robots.Assembly:
        if name not in self._loaded:
            if name not in robots.available():
                raise KeyError(name)
            self._loaded[name] = robots.load(name)
        return self._loaded[name]

    def __iter__(self) -> Iterator[str]:
        return iter(dict.fromkeys([*robots.available(), *self._loaded]))

    def __len__(self) -> int:
        return len(list(iter(self)))

    def __or__(self, more: Mapping[str, robots.Assembly]) -> "Assemblies":
        """These and ``more`` (which win), still loaded on first use."""
        return Assemblies(self._loaded | dict(more))


@pytest.fixture(scope="session")
def assemblies() -> Assemblies:
    """Every assembly of ``robots.available()``, by name (loaded once per session)."""
    return Assemblies()
