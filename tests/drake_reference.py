"""The Drake the recorded references were made on: figures that another Drake's rounding grows
past any tolerance (the on-line estimation of all three tissue parameters, barely excited) are
held on it alone."""

from __future__ import annotations

from importlib.metadata import version

REFERENCE_DRAKE = "1.51."
ON_REFERENCE_DRAKE = version("drake").startswith(REFERENCE_DRAKE)
