"""XCS, the accuracy-based learning classifier system (Butz & Wilson 2001).

A library on its own: numpy only, no robotics. See ``XCS`` for the loop.
"""

from ics_lab.xcs.config import XCSConfig
from ics_lab.xcs.population import Population, condition_to_text, text_to_condition
from ics_lab.xcs.records import ClassifierRecord
from ics_lab.xcs.rules import MatchSetView, RuleLog
from ics_lab.xcs.table import PopulationTable
from ics_lab.xcs.xcs import XCS, Cover, Coverer, RandomCovering, Step

__all__ = [
    "XCS", "XCSConfig", "Cover", "Coverer", "RandomCovering", "Population", "PopulationTable", "Step", "MatchSetView", "RuleLog",
    "ClassifierRecord",
    "condition_to_text", "text_to_condition",
]
