"""Scenario files: TOML loading and validation (:mod:`.loader`)."""
from gdem_fracture.scenario.loader import load_scenario, parse_scenario

__all__ = ["load_scenario", "parse_scenario"]
