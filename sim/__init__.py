"""The SINAR robot and its world: parameters, ray-cast sensing, collisions, captures, respawn."""

from sim.arena import Arena
from sim.controller import Controller
from sim.coverage import CoverageGrid
from sim.params import COLOUR_BLUE, COLOUR_NONE, COLOUR_YELLOW, RobotParams
from sim.step import NO_EVENTS, Capture, Events, Observation, SimState, Simulator

__all__ = ["Arena", "COLOUR_BLUE", "COLOUR_NONE", "COLOUR_YELLOW", "Capture", "Controller",
           "CoverageGrid", "Events", "NO_EVENTS", "Observation", "RobotParams", "SimState", "Simulator"]
