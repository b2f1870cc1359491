"""Particle containers (structure of arrays) as written to model/boundary and model/fluid."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Boundary:
    """Wall particles: position, nearest wall point, outward unit normal there, body id."""

    position: np.ndarray
    surface_point: np.ndarray
    normal: np.ndarray
    body: np.ndarray

    def __len__(self) -> int:
        return len(self.body)

    @staticmethod
    def empty() -> Boundary:
        z = np.empty((0, 3))
        return Boundary(z, z.copy(), z.copy(), np.empty(0, np.int32))

    @staticmethod
    def concat(parts: list[Boundary]) -> Boundary:
        if not parts:
            return Boundary.empty()
        return Boundary(
            np.concatenate([p.position for p in parts]),
            np.concatenate([p.surface_point for p in parts]),
            np.concatenate([p.normal for p in parts]),
            np.concatenate([p.body for p in parts]).astype(np.int32),
        )


@dataclass
class Fluid:
    """Water particles: position and initial velocity, with the index of their water body."""

    position: np.ndarray
    velocity: np.ndarray
    source: np.ndarray  # index into water.bodies (report only)

    def __len__(self) -> int:
        return len(self.position)

    @staticmethod
    def concat(parts: list[Fluid]) -> Fluid:
        if not parts:
            z = np.empty((0, 3))
            return Fluid(z, z.copy(), np.empty(0, np.int32))
        return Fluid(
            np.concatenate([p.position for p in parts]),
            np.concatenate([p.velocity for p in parts]),
            np.concatenate([p.source for p in parts]).astype(np.int32),
        )
