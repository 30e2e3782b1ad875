"""Course-wide settings read from the environment.

ARPA_RUNNING_AS_TEST=1 (set by ``make test``): lessons shorten interactive parts (sliders, live views,
long loops) and never wait for a person. ARPA_ARM=<name> picks the parameter set every lesson loads.
"""

import os

RUNNING_AS_TEST = os.environ.get("ARPA_RUNNING_AS_TEST") == "1"
