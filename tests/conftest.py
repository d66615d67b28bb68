"""Shared helpers for the tests: small scenes built from the shipped ones."""
import pytest

import vibrogym as vg


def small_scene(**changes):
    """A paper-parameter scene with the given overrides (validated)."""
    return vg.load_scene("paper").replace(**changes)


@pytest.fixture
def make_scene():
    return small_scene


def checker_warnings(env) -> list[str]:
    """Run gymnasium's env checker on ``env.unwrapped`` and SB3's (when installed) on ``env``;
    return every warning they raise (unrested piles are physics, not the API: ignored)."""
    import warnings

    from gymnasium.utils.env_checker import check_env
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.simplefilter("ignore", vg.PileNotSettledWarning)
        check_env(env.unwrapped)
        try:
            from stable_baselines3.common.env_checker import check_env as sb3_check
        except ImportError:
            sb3_check = None
        if sb3_check is not None:
            sb3_check(env)
    return [str(w.message) for w in caught]
