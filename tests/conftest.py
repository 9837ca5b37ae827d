"""Suite-wide settings.

Under CI (``CI`` set, as ``.ci/run`` is run) hypothesis draws its examples from a fixed
seed per test (``derandomize``), so a landing run cannot fail on a case no earlier run saw;
locally it explores fresh examples every run, which is where new cases are found (pin a
found one with ``@example``). ``HYPOTHESIS_PROFILE=explore`` or ``ci`` overrides.
"""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("explore", print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "explore"))
