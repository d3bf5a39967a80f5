"""The steady-state record: shape, parameters and provenance, with npz and VTK
export."""
from __future__ import annotations

import json
import os
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .geometry import Resolution, build_mesh, unfold

STATE_FORMAT = "capscale-state-1"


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
            "quadrature": self.quadrature,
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
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp.npz")
        os.close(fd)
        try:
            np.savez_compressed(tmp, x=self.x, meta=np.array(json.dumps(meta)))
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        return path

    @classmethod
    def load(cls, path) -> "State":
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
        if meta.get("format") != STATE_FORMAT:
            raise StateFileError(f"{path}: unknown state format {meta.get('format')!r}")
        res = Resolution(*[t(v) for t, v in zip((int, int, float), meta["resolution"])])
        mesh = build_mesh(res)
        if x.shape != (mesh.n_nodes, 3):
            raise StateFileError(f"{path}: positions of shape {x.shape} do not match "
                                 f"resolution {res.as_tuple()} ({mesh.n_nodes} nodes)")
        return cls(law=meta["law"], C=float(meta["C"]), Ca=float(meta["Ca"]), resolution=res,
                   x=x, converged=bool(meta["converged"]), reason=meta["reason"],
                   residual=float(meta["residual"]), volume_error=float(meta["volume_error"]),
                   iterations=int(meta["iterations"]),
                   linear_iterations=int(meta["linear_iterations"]),
                   wall_time=float(meta["wall_time"]), version=meta["version"],
                   multiplier=float(meta.get("multiplier", 0.0)),
                   history=list(meta.get("history", [])),
                   quadrature=meta.get("quadrature"))

    def to_vtk(self, path, subdivide: bool = True) -> Path:
        """Export the whole closed surface (all eight octants) for ParaView:
        every spectral element is cut into bilinear quads through its GLL
        nodes.  Point data: displacement from the reference sphere."""
        import meshio

        mesh = self.mesh
        full, pts, _ = unfold(mesh, self.x)
        n = mesh.n
        quads = []
        for e in range(full.n_elements):
            c = full.conn[e]
            for i in range(n - 1):
                for j in range(n - 1):
                    quads.append([c[i, j], c[i + 1, j], c[i + 1, j + 1], c[i, j + 1]])
        m = meshio.Mesh(pts, [("quad", np.array(quads))],
                        point_data={"displacement": pts - full.X})
        path = Path(path)
        m.write(path)
        return path

    def to_dict(self) -> dict:
        d = asdict(self)
        d["x"] = self.x.tolist()
        d["resolution"] = list(self.resolution.as_tuple())
        return d
