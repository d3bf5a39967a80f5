"""The steady-state record: shape, parameters and provenance, with npz and VTK
export."""
from __future__ import annotations

import json
import os
import tempfile
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from .geometry import IMAGES, Resolution, build_mesh, unfold

STATE_FORMAT = "capscale-state-1"


def _meta_number(meta, key, default=None, finite=True) -> float:
    """A numeric metadata field (KeyError when missing and no default)."""
    v = meta.get(key, default) if default is not None else meta[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"field {key!r} must be a number, got {v!r}")
    if finite and not np.isfinite(v):
        raise ValueError(f"field {key!r} must be finite, got {v!r}")
    return float(v)


def _meta_integer(meta, key) -> int:
    v = meta[key]
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise ValueError(f"field {key!r} must be a non-negative integer, got {v!r}")
    return v


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


class StateFileError(ValueError):
    """A file is not a readable capscale state."""


@dataclass
class State:
    """A (possibly failed) steady state of the capsule.

    ``x`` are the octant node positions (nodes are material points; their
    reference positions are those of ``build_mesh(resolution)``).  Lengths are
    in units of a, velocities in Gs/mu, tensions in Gs.
    """

    law: str
    C: float
    Ca: float
    resolution: Resolution
    x: np.ndarray
    converged: bool
    reason: str
    residual: float          # max |u + m n| / (G a) over all nodes
    volume_error: float      # |V - V0| / V0
    iterations: int          # Newton iterations
    linear_iterations: int   # GMRES iterations (= extra velocity evaluations)
    wall_time: float         # seconds
    version: str
    multiplier: float = 0.0  # volume multiplier m / (G a): uniform normal velocity (leak)
    history: list = field(default_factory=list)  # residual per Newton step
    quadrature: dict | None = None  # single-layer rule override (None: the default)
    numerics: str = ""       # numerics set of the defaults (solver/numerics.py; "": unrecorded)

    # ------------------------------------------------------------------
    @property
    def mesh(self):
        return build_mesh(self.resolution)

    @property
    def status(self) -> str:
        return "converged" if self.converged else "failed"

    def extents(self) -> tuple[float, float, float]:
        """Lc, Sc, Wc from the node extremes (measurement gives exact ones)."""
        return tuple(float(v) for v in np.abs(self.x).max(axis=0))

    def summary(self) -> dict:
        Lc, Sc, Wc = self.extents()
        return {
            "law": self.law, "C": self.C, "Ca": self.Ca,
            "resolution": list(self.resolution.as_tuple()),
            "status": self.status, "reason": self.reason,
            "Lc_nodes": Lc, "Sc_nodes": Sc, "Wc_nodes": Wc,
            "D_nodes": (Lc - Sc) / (Lc + Sc),
            "residual": self.residual, "volume_error": self.volume_error,
            "volume_multiplier": self.multiplier,
            "iterations": self.iterations, "linear_iterations": self.linear_iterations,
            "wall_time": self.wall_time, "version": self.version,
            "numerics": self.numerics, "quadrature": self.quadrature,
        }

    def summary_line(self) -> str:
        s = self.summary()
        return (f"{s['status']}: {self.law} C={self.C:g} Ca={self.Ca:g} "
                f"res={self.resolution.as_tuple()} Lc={s['Lc_nodes']:.6f} "
                f"Sc={s['Sc_nodes']:.6f} Wc={s['Wc_nodes']:.6f} "
                f"residual={self.residual:.2e} dV/V={self.volume_error:.1e} "
                f"newton={self.iterations} gmres={self.linear_iterations} "
                f"time={self.wall_time:.1f}s" + ("" if self.converged else f" ({self.reason})"))

    # ------------------------------------------------------------------
    def save(self, path) -> Path:
        """Write an npz file atomically (temporary file + rename)."""
        path = Path(path)
        meta = {
            "format": STATE_FORMAT, "law": self.law, "C": self.C, "Ca": self.Ca,
            "resolution": list(self.resolution.as_tuple()), "converged": self.converged,
            "reason": self.reason, "residual": self.residual,
            "volume_error": self.volume_error, "iterations": self.iterations,
            "linear_iterations": self.linear_iterations, "wall_time": self.wall_time,
            "version": self.version, "multiplier": self.multiplier,
            "history": [float(h) for h in self.history],
        }
        if self.quadrature:
            meta["quadrature"] = self.quadrature
        if self.numerics:
            meta["numerics"] = self.numerics
        if path.exists() and not path.is_file():
            raise StateFileError(f"{path}: exists and is not a regular file; not replaced")
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp.npz")
        os.close(fd)
        try:
            np.savez_compressed(tmp, x=self.x, meta=np.array(json.dumps(meta)))
            os.chmod(tmp, 0o666 & ~_umask())   # mkstemp makes 0600; honour the umask
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        return path

    @classmethod
    def load(cls, path) -> "State":
        """Read a state file, validating every field (StateFileError names the
        file and the field)."""
        path = Path(path)
        if not path.is_file():
            raise StateFileError(f"{path}: no such file")
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                x = np.array(z["x"], dtype=float)
        except Exception as exc:  # zip errors, missing keys, bad json
            raise StateFileError(f"{path}: not a capscale state file "
                                 f"({exc.__class__.__name__})") from exc
        if not isinstance(meta, dict):
            raise StateFileError(f"{path}: metadata is not a JSON object")
        if meta.get("format") != STATE_FORMAT:
            raise StateFileError(f"{path}: unknown state format {meta.get('format')!r} "
                                 f"(this capscale reads {STATE_FORMAT!r})")
        try:
            return cls._from_meta(meta, x)
        except (KeyError, TypeError, ValueError) as exc:
            what = f"missing field {exc}" if isinstance(exc, KeyError) else str(exc)
            raise StateFileError(f"{path}: {what}") from None

    @classmethod
    def _from_meta(cls, meta: dict, x: np.ndarray) -> "State":
        from .laws import check_law

        number = partial(_meta_number, meta)
        integer = partial(_meta_integer, meta)
        law, C = check_law(meta["law"], number("C"))
        Ca = number("Ca")
        if Ca < 0:
            raise ValueError(f"field 'Ca' must be >= 0, got {Ca}")
        r = meta["resolution"]
        if not isinstance(r, list) or len(r) not in (3, 4, 6, 8):
            raise ValueError("field 'resolution' must be [order, nsub, tip(, grade(, layers, "
                             f"ratio(, rim, rim_ratio)))], got {r!r}")
        res = Resolution.parse(tuple(r))
        mesh = build_mesh(res)
        if x.shape != (mesh.n_nodes, 3):
            raise ValueError(f"positions of shape {x.shape} do not match resolution "
                             f"{res.as_tuple()} ({mesh.n_nodes} nodes)")
        converged = meta["converged"]
        if not isinstance(converged, bool):
            raise ValueError(f"field 'converged' must be true or false, got {converged!r}")
        if converged and not np.all(np.isfinite(x)):
            raise ValueError("a converged state with non-finite positions")
        quad = meta.get("quadrature")
        if quad is not None:
            from .quadrature import QuadratureRule
            QuadratureRule.from_dict(quad)
        hist = meta.get("history", [])
        if not isinstance(hist, list):
            raise ValueError("field 'history' must be a list")
        return cls(law=law, C=C, Ca=Ca, resolution=res, x=x, converged=converged,
                   reason=str(meta["reason"]),
                   residual=number("residual", finite=converged),
                   volume_error=number("volume_error", finite=converged),
                   iterations=integer("iterations"),
                   linear_iterations=integer("linear_iterations"),
                   wall_time=number("wall_time"), version=str(meta["version"]),
                   multiplier=number("multiplier", 0.0, finite=converged),
                   history=[float(h) for h in hist], quadrature=quad,
                   numerics=str(meta.get("numerics", "")))

    def to_vtk(self, path, subdivide: bool = True, fields: dict | None = None) -> Path:
        """Export the whole closed surface (all eight octants) for ParaView:
        every spectral element is cut into bilinear quads through its GLL
        nodes.  Point data: displacement from the reference sphere, and any
        octant-symmetric nodal vector ``fields`` (name -> (nodes, 3), e.g. a
        stability mode), mirrored like the positions."""
        import meshio

        mesh = self.mesh
        full, pts, index = unfold(mesh, self.x)
        data = {"displacement": pts - full.X}
        for name, v in (fields or {}).items():
            v = np.asarray(v, dtype=float).reshape(mesh.n_nodes, 3)
            F = np.zeros_like(pts)
            for s_, R in enumerate(IMAGES):
                F[index[s_]] = v * R
            data[name] = F
        n = mesh.n
        quads = []
        for e in range(full.n_elements):
            c = full.conn[e]
            for i in range(n - 1):
                for j in range(n - 1):
                    quads.append([c[i, j], c[i + 1, j], c[i + 1, j + 1], c[i, j + 1]])
        m = meshio.Mesh(pts, [("quad", np.array(quads))], point_data=data)
        path = Path(path)
        m.write(path)
        return path

    def to_dict(self) -> dict:
        d = asdict(self)
        d["x"] = self.x.tolist()
        d["resolution"] = list(self.resolution.as_tuple())
        return d
