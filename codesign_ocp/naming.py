"""Names of NLP variables and constraints: (group, component, scenario, time) for every index."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

_PHRASE = {
    "defects": "defect of state {c}",
    "path": "path constraint {c}",
    "boundary": "boundary constraint {c}",
    "design_constraints": "design constraint {c}",
    "design": "design variable {c}",
    "states": "state {c}",
    "interior": "interior value of state {c}",
    "controls": "control {c}",
    "control_rate": "rate of control {c}",
    "control_continuity": "continuity of control {c}",
    "algebraics": "algebraic {c}",
    "algebraic": "algebraic equation of {c}",
    "final_time": "final time",
}


@dataclass
class IndexTable:
    """Parallel arrays naming each entry of a vector; `add` appends a block of entries."""

    group: list[np.ndarray] = field(default_factory=list)
    component: list[np.ndarray] = field(default_factory=list)
    scenario: list[np.ndarray] = field(default_factory=list)
    time: list[np.ndarray] = field(default_factory=list)
    blocks: list[tuple[str, int, int]] = field(default_factory=list)
    _frozen: tuple | None = None

    def add(self, group: str, component, scenario: str | None, time, size: int | None = None):
        """Append entries: component and time are arrays (broadcast to a common size)."""
        comp = np.asarray(component, dtype=object)
        tm = np.asarray(time, dtype=float)
        n = size if size is not None else max(comp.size, tm.size)
        comp = np.broadcast_to(comp, (n,)) if comp.size == 1 else comp.ravel()
        tm = np.broadcast_to(tm, (n,)) if tm.size == 1 else tm.ravel()
        if comp.size != n or tm.size != n:
            raise ValueError("component and time arrays do not match the block size")
        start = len(self)
        self.group.append(np.full(n, group, dtype=object))
        self.component.append(np.asarray(comp, dtype=object))
        self.scenario.append(np.full(n, scenario or "", dtype=object))
        self.time.append(np.asarray(tm, dtype=float))
        self.blocks.append((group if not scenario else f"{group}.{scenario}", start, start + n))
        self._frozen = None
        return slice(start, start + n)

    def _arrays(self):
        if self._frozen is None:

            def cat(a, dt):
                return np.concatenate(a) if a else np.zeros(0, dtype=dt)

            self._frozen = (
                cat(self.group, object),
                cat(self.component, object),
                cat(self.scenario, object),
                cat(self.time, float),
            )
        return self._frozen

    def __len__(self) -> int:
        return int(sum(g.size for g in self.group))

    def entry(self, i: int) -> dict:
        """The (group, component, scenario, time) of entry i."""
        g, c, s, t = (a[i] for a in self._arrays())
        return {
            "group": g,
            "component": c,
            "scenario": s or None,
            "time": None if np.isnan(t) else float(t),
        }

    def name(self, i: int) -> str:
        """A sentence naming entry i, e.g. 'defect of state xs at t = 12.3 s in scenario flight'."""
        e = self.entry(i)
        group = e["group"].split(".")[0]
        text = _PHRASE.get(group, group + " {c}").format(c=e["component"])
        if group == "design" and "." in e["group"]:
            text += f" ({e['group'].split('.', 1)[1]})"
        if e["time"] is not None:
            text += f" at t = {e['time']:.6g} s"
        if e["scenario"]:
            text += f" in scenario {e['scenario']}"
        return text

    def block_names(self) -> list[str]:
        """Block names in order, merged when the same name repeats (e.g. design groups)."""
        seen: list[str] = []
        for name, _, _ in self.blocks:
            if name not in seen:
                seen.append(name)
        return seen

    def block_indices(self, name: str) -> np.ndarray:
        """Every index of the blocks named `name` (repeated blocks merged)."""
        return np.concatenate(
            [np.arange(a, b) for n, a, b in self.blocks if n == name] or [np.zeros(0, int)]
        )
