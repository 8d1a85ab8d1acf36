"""Shared test setup: headless matplotlib and the hypothesis profiles."""

import os

import matplotlib

matplotlib.use("Agg")

from hypothesis import HealthCheck, settings

# The hypothesis profiles. "default" is what the README's test command runs,
# "ci" the same counts with reproduction blobs in failure reports (chosen when
# CI is set), "quick" a tenth of the examples for iterating locally
# (HYPOTHESIS_PROFILE=quick). A property test that needs more examples than
# the profile's max_examples asks for a multiple of it, so every profile
# scales every test:
#     @settings(max_examples=6 * settings.default.max_examples)
# (settings.default is the loaded profile when test modules are imported).
_COMMON = {"deadline": None, "suppress_health_check": [HealthCheck.too_slow]}
settings.register_profile("default", max_examples=100, **_COMMON)
settings.register_profile("ci", max_examples=100, print_blob=True, **_COMMON)
settings.register_profile("quick", max_examples=10, **_COMMON)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI") else "default"))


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
