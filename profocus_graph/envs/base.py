"""The environment contract every source of observations implements.

A :class:`World` holds what is shared and read-only (navigation graphs, image caches, episodes);
:meth:`World.env` gives a fresh :class:`NavEnv` with one episode's state, so evaluations can run many
episodes at once. ``NavEnv.reset(task)`` places the agent; ``NavEnv.step(viewpoint)`` moves it to a
navigable neighbour and turns it to face the direction of the move, as the Matterport3D simulator
does. The observation is plain data; images are fetched on demand with :meth:`NavEnv.panorama` and
:meth:`NavEnv.depth`, so text-only environments pay nothing for them.

Angles are radians in the Matterport3D convention: heading 0 = +y, clockwise positive, absolute
headings in [0, 2π), relative headings in (−π, π] (positive = to the agent's right).

Panorama frame: equirectangular, width ``F``, height ``F // 2``, centred on the agent's current
heading. Column ``x`` (pixel centre ``x + 0.5``) looks at relative heading ``2π (x + 0.5) / F − π``;
row ``y`` looks at elevation ``π/2 − π (y + 0.5) / H``. A box ``(x1, y1, x2, y2)`` therefore has
relative heading ``π (x1 + x2 − F) / F`` — the paper's eq. 2.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from profocus_graph.datasets.episode import Episode, Task
from profocus_graph.datasets.navgraph import NavGraph, wrap_angle
from profocus_graph.errors import EnvError

__all__ = [
    "Candidate",
    "SceneObject",
    "Sector",
    "Observation",
    "NavEnv",
    "World",
    "GraphEnv",
    "pano_x_to_heading",
    "heading_to_pano_x",
]

Box = tuple[int, int, int, int]


def pano_x_to_heading(x: float, width: int) -> float:
    """Relative heading (radians) of panorama column coordinate ``x`` (continuous, 0 … width)."""
    return 2.0 * math.pi * x / width - math.pi


def heading_to_pano_x(rel_heading: float, width: int) -> float:
    """Continuous panorama x coordinate of a relative heading."""
    return (wrap_angle(rel_heading) + math.pi) / (2.0 * math.pi) * width


@dataclass(frozen=True, slots=True)
class Candidate:
    """A navigable neighbour of the current viewpoint."""

    viewpoint: str
    heading: float
    """Absolute heading from the current viewpoint, [0, 2π)."""
    rel_heading: float
    """Heading relative to the agent's current heading, (−π, π], positive = right."""
    elevation: float
    distance: float
    """Euclidean distance in metres."""


@dataclass(frozen=True, slots=True)
class SceneObject:
    """An object the environment knows is visible from the current viewpoint.

    Synthetic houses give ground truth (with colour and material); the Matterport3D text world gives
    REVERIE's boxes and NavGPT's distances. Detectors are free to ignore these and look at pixels.
    """

    name: str
    heading: float
    """Absolute heading of the middle of the object's visible part, [0, 2π) (consistent with its box
    through eq. 2 when something hides part of the object)."""
    elevation: float
    distance: float | None
    """Metres from the viewpoint, when known."""
    box: Box | None = None
    """Box in the current panorama frame (x1, y1, x2, y2), when the environment has a panorama. An
    object cut by the seam behind the agent has ``x2 > F`` (columns wrap modulo F)."""
    attributes: tuple[str, ...] = ()
    """Attributes such as colour and material, when known (synthetic houses)."""
    object_id: str | None = None
    room: str | None = None


@dataclass(frozen=True, slots=True)
class Sector:
    """Text content of one heading sector (NavGPT layout: 8 sectors of 45°, absolute headings)."""

    index: int
    heading_start: float
    heading_end: float
    caption: str
    """Captions of the sector (``down: … / middle: … / top: …`` in the text world)."""
    summary: str | None = None
    objects: tuple[SceneObject, ...] = ()


@dataclass(frozen=True, slots=True)
class Observation:
    """What the agent perceives at one step. Plain, immutable data."""

    scan: str
    viewpoint: str
    heading: float
    elevation: float
    step: int
    """Number of moves made so far in this episode."""
    position: tuple[float, float, float]
    candidates: tuple[Candidate, ...]
    objects: tuple[SceneObject, ...] = ()
    sectors: tuple[Sector, ...] = ()
    room: str | None = None
    """Room label where the environment knows it (synthetic houses); agents may use it as a caption."""
    summary: str | None = None
    """One sentence about the whole viewpoint, where the environment has one (the text world's NavGPT
    ``observations_summarized``, written to follow the words "the scene from the viewpoint is a")."""
    has_panorama: bool = False
    panorama_size: tuple[int, int] | None = None
    """(width, height) of :meth:`NavEnv.panorama`, when there is one."""

    def candidate(self, viewpoint: str) -> Candidate | None:
        for c in self.candidates:
            if c.viewpoint == viewpoint:
                return c
        return None


class NavEnv(ABC):
    """One episode's environment state. Make one with :meth:`World.env`."""

    @abstractmethod
    def reset(self, task: Task) -> Observation:
        """Place the agent at ``task.start`` facing ``task.heading`` and return the first observation."""

    @abstractmethod
    def step(self, viewpoint: str) -> Observation:
        """Move to a navigable neighbour, facing the direction of the move; :class:`EnvError` otherwise."""

    @abstractmethod
    def observe(self) -> Observation:
        """The current observation (no move)."""

    @property
    @abstractmethod
    def graph(self) -> NavGraph:
        """The current scan's full navigation graph (for scoring and for following known paths)."""

    @property
    @abstractmethod
    def trajectory(self) -> list[tuple[str, float, float]]:
        """Every pose so far, start first: ``(viewpoint, heading, elevation)``."""

    def panorama(self) -> np.ndarray | None:
        """RGB uint8 ``H×W×3`` equirectangular panorama centred on the current heading, or None."""
        return None

    def depth(self) -> np.ndarray | None:
        """Float32 ``H×W`` depth in metres aligned with :meth:`panorama`, or None."""
        return None

    def move_along(self, path: Sequence[str]) -> Observation:
        """Follow ``path`` (starting at the current viewpoint or its first neighbour) one edge at a time."""
        obs = self.observe()
        for vp in path:
            if vp == obs.viewpoint:
                continue
            obs = self.step(vp)
        return obs


class World(ABC):
    """A source of scans, episodes and environments."""

    name: str = "world"

    @abstractmethod
    def graph(self, scan: str) -> NavGraph:
        """The navigation graph of ``scan``."""

    @abstractmethod
    def env(self) -> NavEnv:
        """A fresh environment for one episode."""

    @abstractmethod
    def episodes(self, dataset: str, split: str) -> list[Episode]:
        """The episodes of a dataset split this world can serve."""


@dataclass
class GraphEnv(NavEnv):
    """A :class:`NavEnv` whose moves and candidates come from a navigation graph.

    Subclasses add what the agent sees by overriding :meth:`_decorate` (objects, sectors, room) and
    :meth:`panorama` / :meth:`depth`.
    """

    world: World
    _graph: NavGraph | None = field(default=None, init=False)
    _vp: str | None = field(default=None, init=False)
    _heading: float = field(default=0.0, init=False)
    _elevation: float = field(default=0.0, init=False)
    _traj: list[tuple[str, float, float]] = field(default_factory=list, init=False)
    _task: Task | None = field(default=None, init=False)

    def reset(self, task: Task) -> Observation:
        g = self.world.graph(task.scan)
        g.check(task.start)
        self._graph, self._task = g, task
        self._vp, self._heading, self._elevation = task.start, task.heading % (2 * math.pi), 0.0
        self._traj = [(self._vp, self._heading, self._elevation)]
        return self.observe()

    def _require(self) -> NavGraph:
        if self._graph is None or self._vp is None:
            raise EnvError("the environment has no episode: call reset(task) before step() or observe()")
        return self._graph

    def step(self, viewpoint: str) -> Observation:
        g = self._require()
        if not g.graph.has_edge(self._vp, viewpoint):
            raise EnvError(
                f"scan {g.scan!r}: {viewpoint!r} is not a navigable neighbour of {self._vp!r} "
                f"(neighbours: {', '.join(g.neighbors(self._vp))})"
            )
        self._heading, self._elevation = g.heading_elevation(self._vp, viewpoint)
        self._elevation = 0.0  # the agent levels its gaze after moving, as R2R agents do
        self._vp = viewpoint
        self._traj.append((self._vp, self._heading, self._elevation))
        return self.observe()

    @property
    def graph(self) -> NavGraph:
        return self._require()

    @property
    def trajectory(self) -> list[tuple[str, float, float]]:
        return list(self._traj)

    @property
    def viewpoint(self) -> str:
        self._require()
        return self._vp  # type: ignore[return-value]

    @property
    def heading(self) -> float:
        return self._heading

    def candidates(self) -> tuple[Candidate, ...]:
        g = self._require()
        out = []
        for nb in g.neighbors(self._vp):
            h, e = g.heading_elevation(self._vp, nb)
            out.append(
                Candidate(
                    viewpoint=nb,
                    heading=h,
                    rel_heading=wrap_angle(h - self._heading),
                    elevation=e,
                    distance=g.edge_length(self._vp, nb),
                )
            )
        return tuple(out)

    def observe(self) -> Observation:
        g = self._require()
        base = Observation(
            scan=g.scan,
            viewpoint=self._vp,  # type: ignore[arg-type]
            heading=self._heading,
            elevation=self._elevation,
            step=len(self._traj) - 1,
            position=g.positions[self._vp],  # type: ignore[index]
            candidates=self.candidates(),
        )
        return self._decorate(base)

    def _decorate(self, obs: Observation) -> Observation:
        """Add what this environment's agent sees. The base adds nothing."""
        return obs
