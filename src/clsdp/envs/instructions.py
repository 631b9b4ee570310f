"""Language instructions of the six tasks: 100 training and 100 held-out phrasings each.

Phrasings are the product of task-specific cores with shared openers and closers, deduplicated,
ordered by a fixed-seed shuffle and split into two disjoint halves. No language model runs at any
time, so the lists are identical on every machine. One phrasing is drawn per episode from the
env's seeded RNG and shared by all agents.
"""

from __future__ import annotations

import itertools
from functools import cache
from typing import Literal

import numpy as np

Split = Literal["train", "heldout"]
SPLITS: tuple[str, ...] = ("train", "heldout")
PHRASINGS_PER_SPLIT = 100

_OPENERS = ("", "Please ", "Robots, ", "Team, ", "Now ", "Together, ", "Work together and ")
_CLOSERS = ("", " carefully", " as a team", " without dropping anything", " step by step", " smoothly")

_CORES: dict[str, tuple[str, ...]] = {
    "LiftBarrier": (
        "lift the barrier",
        "raise the barrier off the table",
        "pick up the long barrier from both ends",
        "grab both ends of the barrier and lift it",
        "hold the barrier level and lift it up",
        "lift the steel barrier together",
    ),
    "PlaceFood": (
        "put the steak into the pot",
        "lift the pot lid and place the meat inside",
        "open the pot and drop the steak in",
        "one arm holds the lid up while the other puts the meat in the pot",
        "place the food in the pot",
        "take the lid off and put the steak in the pot",
    ),
    "TwoRobotsStackCube": (
        "stack the green cube on the blue cube on the target",
        "place the blue cube on the target, then stack the green cube on it",
        "build a two-cube tower on the red target",
        "put the blue cube on the goal and the green one on top",
        "stack the cubes on the target, blue first",
        "make a stack of blue and green cubes on the target",
    ),
    "CameraAlignment": (
        "lift the camera and hold the steak up in front of it",
        "raise the camera from both sides and lift the meat",
        "pick up the camera together and raise the steak",
        "hold the camera up and bring the meat in front of the lens",
        "lift the camera off the pedestal and lift the steak",
        "align the camera with the raised steak",
    ),
    "ThreeRobotsStackCube": (
        "stack the red cube on the green cube on the blue cube on the target",
        "build a three-cube tower on the target: blue, then green, then red",
        "place the blue cube on the goal, the green one on it and the red one on top",
        "stack all three cubes on the red target",
        "make a tower of three cubes on the target, blue at the bottom",
        "put the cubes on the target in the order blue, green, red",
    ),
    "TakePhoto": (
        "take a photo of the steak",
        "lift the camera, hold the steak in front of it and press the shutter",
        "photograph the meat",
        "raise the camera together, show it the steak and take a picture",
        "press the camera button while the steak is in front of the lens",
        "snap a picture of the steak with the camera",
    ),
}
TASK_NAMES: tuple[str, ...] = tuple(_CORES)


def _compose(opener: str, core: str, closer: str) -> str:
    text = opener + (core[0].lower() + core[1:] if opener else core[0].upper() + core[1:])
    return f"{text}{closer}."


@cache
def _all_phrasings(task: str) -> tuple[str, ...]:
    if task not in _CORES:
        raise KeyError(f"unknown task {task!r}; known tasks: {', '.join(TASK_NAMES)}")
    unique = sorted({_compose(o, c, e) for o, c, e in itertools.product(_OPENERS, _CORES[task], _CLOSERS)})
    order = np.random.RandomState(sum(map(ord, task))).permutation(len(unique))
    return tuple(unique[i] for i in order)


def phrasings(task: str, split: Split) -> tuple[str, ...]:
    """The `PHRASINGS_PER_SPLIT` phrasings of `task` for `split` ("train" or "heldout")."""
    if split not in SPLITS:
        raise ValueError(f"instruction split must be one of {SPLITS}, got {split!r}")
    everything = _all_phrasings(task)
    start = 0 if split == "train" else PHRASINGS_PER_SPLIT
    return everything[start : start + PHRASINGS_PER_SPLIT]
