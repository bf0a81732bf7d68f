"""The tests' independent reference math lives in the harness
(``finite_screw.validation.references``) so that ``core_residuals`` can use it
from an installed package; the tests import it from here as ``from utils import ...``."""

from finite_screw.validation.references import *  # noqa: F401,F403
from finite_screw.validation.references import ScrewParams  # noqa: F401
