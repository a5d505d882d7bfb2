"""Shared test configuration: the checkout first on sys.path, and the hypothesis profiles (the
factories the tests share are in ``tests/helpers.py``).

Profiles: ``ci`` (default, fast) and ``thorough`` (select with
``HYPOTHESIS_PROFILE=thorough``; many more examples, for runs outside CI).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from hypothesis import HealthCheck, settings

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

# The selection properties keep only the states their claim is about (feasible, or not), with
# assume(): hypothesis may then report "filter_too_much" depending on which constants it happens to
# mine from the project's sources, so that health check is off; the properties still run on every
# accepted example (see the statistics with --hypothesis-show-statistics).
_SUPPRESS = [HealthCheck.too_slow, HealthCheck.filter_too_much]
settings.register_profile("ci", max_examples=40, deadline=None, suppress_health_check=_SUPPRESS, derandomize=True)
settings.register_profile("thorough", max_examples=1000, deadline=None, suppress_health_check=_SUPPRESS)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
