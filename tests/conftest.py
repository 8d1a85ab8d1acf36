"""Shared test setup: headless matplotlib and the hypothesis profiles."""

import os

import matplotlib

matplotlib.use("Agg")

from hypothesis import HealthCheck, settings

# "default" is what the README's test command runs; "quick" is for iterating
# locally (HYPOTHESIS_PROFILE=quick).
settings.register_profile("default", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("quick", max_examples=50, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


def grade_sandbox_options() -> dict:
    """``grade()`` options for tests that grade notebooks but are not about the sandbox.

    CI installs bubblewrap (``.ci/run``), so there every grading test runs in
    the real sandbox and a broken one fails. On a developer's machine without
    it, those tests fall back to ``unsafe_sandbox=True`` instead of failing;
    the isolation tests themselves (``test_grading_isolation.py``) do not.
    """
    if os.environ.get("CI"):
        return {}
    from robotraj_gym.grading.isolation import SandboxUnavailableError, require

    try:
        require()
    except SandboxUnavailableError:
        return {"unsafe_sandbox": True}
    return {}
