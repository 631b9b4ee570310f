"""Language instructions of the six tasks: 100 training and 100 held-out phrasings each.

Each split is the product of its own task-specific sentence cores with its own openers and closers,
deduplicated and ordered by a fixed-seed shuffle. The held-out cores are other sentences, not other
wrappings of the training ones: other verbs, other object words ("block" for "cube", "beef" for
"steak", "disc" for "target"), other word order, so that no held-out phrasing shares a core, an
opener, a closer or any three consecutive words with a training phrasing (tests/envs/
test_instructions_and_render.py checks it). No language model runs at any time, so the lists are
identical on every machine. One phrasing is drawn per episode from the env's seeded RNG and shared
by all agents.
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

_HELDOUT_OPENERS = ("", "Arms, ", "Okay, ", "Crew, ", "Next: ", "Listen: ")
_HELDOUT_CLOSERS = ("", " with care", " please", " at once", " slowly", ", thanks")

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
_HELDOUT_CORES: dict[str, tuple[str, ...]] = {
    "LiftBarrier": (
        "hoist the long bar up by its two sides",
        "each arm takes one side of the rail, and up it goes",
        "get that metal beam into the air between you",
        "elevate the horizontal pole off the tabletop",
        "with one gripper at either tip, bring the bar upward",
        "heave the beam up, keeping it flat",
    ),
    "PlaceFood": (
        "uncover the saucepan and slip the beef into it",
        "the beef goes into the cooking vessel once its cover is raised",
        "while one gripper keeps the cover up, the second one loads the beef",
        "transfer the piece of beef into the saucepan",
        "get the cover out of the way and deposit the beef in the vessel",
        "remove the cover, then set the beef down inside the saucepan",
    ),
    "TwoRobotsStackCube": (
        "first set the blue block down on the marked disc, afterwards rest the green block over it",
        "the green block belongs above the blue block, which sits on the disc",
        "pile up the two blocks on the circle, blue underneath",
        "lay the blue block on the circular marker and then the green block upon it",
        "two blocks, one pile, on the marker: blue at the base, green above",
        "position the blue block on the disc; then crown it with the green block",
    ),
    "CameraAlignment": (
        "get the recording device off its stand and keep the beef where it looks",
        "two arms elevate the device while the third brings the beef up before it",
        "hoist the imaging device and show it the piece of beef",
        "the beef should hover facing the device once the device is up",
        "elevate the imaging device from its stand and present the beef to it",
        "carry the imaging device upward and position the beef ahead of it",
    ),
    "ThreeRobotsStackCube": (
        "pile the three blocks on the disc with blue lowest and red highest",
        "blue block onto the marker first, green block over that, red block last",
        "the red block crowns a pile whose middle is green and whose base is blue, on the circle",
        "lay down the blue block on the circular marker, rest the green block upon it, finish with the red block",
        "assemble a pile of three blocks over the disc, starting from the blue block",
        "set each block in turn, blue, green and red, into one pile on the marker",
    ),
    "TakePhoto": (
        "capture an image of the beef",
        "get a shot of the piece of beef with the imaging device",
        "hoist the imaging device, present the beef to it and click its trigger",
        "with the beef facing the device, push the release button",
        "record a still of the beef once the device is up",
        "elevate the device together, keep the beef before it and fire the trigger",
    ),
}
"""Held-out sentence cores: none shares three consecutive words with a training phrasing."""
TASK_NAMES: tuple[str, ...] = tuple(_CORES)


def _compose(opener: str, core: str, closer: str) -> str:
    text = opener + (core[0].lower() + core[1:] if opener else core[0].upper() + core[1:])
    return f"{text}{closer}."


def _shuffled_product(task: str, openers: tuple[str, ...], cores: tuple[str, ...], closers: tuple[str, ...],
                      seed: int) -> tuple[str, ...]:
    unique = sorted({_compose(o, c, e) for o, c, e in itertools.product(openers, cores, closers)})
    order = np.random.RandomState(seed).permutation(len(unique))
    return tuple(unique[i] for i in order)


@cache
def _split_phrasings(task: str, split: Split) -> tuple[str, ...]:
    if task not in _CORES:
        raise KeyError(f"unknown task {task!r}; known tasks: {', '.join(TASK_NAMES)}")
    seed = sum(map(ord, task))
    if split == "train":  # the first PHRASINGS_PER_SPLIT of this order, as the demos recorded them
        return _shuffled_product(task, _OPENERS, _CORES[task], _CLOSERS, seed)[:PHRASINGS_PER_SPLIT]
    return _shuffled_product(task, _HELDOUT_OPENERS, _HELDOUT_CORES[task], _HELDOUT_CLOSERS,
                             seed + 1)[:PHRASINGS_PER_SPLIT]


def phrasings(task: str, split: Split) -> tuple[str, ...]:
    """The `PHRASINGS_PER_SPLIT` phrasings of `task` for `split` ("train" or "heldout")."""
    if split not in SPLITS:
        raise ValueError(f"instruction split must be one of {SPLITS}, got {split!r}")
    return _split_phrasings(task, split)


def sentence_cores(task: str, split: Split) -> tuple[str, ...]:
    """The sentence cores `split`'s phrasings of `task` are built from."""
    return (_CORES if split == "train" else _HELDOUT_CORES)[task]
