"""Checkpoints of a staged run: the whole model between two stages, on disk.

A checkpoint is written before the first stage and after every stage, to
``<run folder>/checkpoint.pkl`` (a temporary name, then an atomic rename), so that at any
moment the file holds the state from which the next stage starts. It holds:

- the :class:`~geosim.stages.tunnel.TunnelModel` as one pickle: the FE model and its
  activation masks (``hex_active``, ``shell_active``), every array of the FE state
  (displacements, velocities, rotations, element stresses and strains, the shells'
  reference displacements stored by ``activate_lining``, the kernels' scratch buffers), the
  boundary conditions of the last stage, and the DE part when there is one (spheres with
  their activation and ids, the neighbour list with its shear and rolling history, the
  interface's candidate list and contact history, the facets);
- the stage records and the results snapshots of the stages done so far, and the summary
  line of each;
- the index of the next stage, and the SHA-256 of the resolved scene (TOML text), so that
  a resume refuses a scene that has changed since.

Pickling the model object as a whole, rather than listing its arrays, keeps checkpoints
complete when the model gains fields. Every member is plain Python, numpy or pydantic
(no numba-typed containers); :func:`save_checkpoint` fails loudly if that ever changes.
"""

from __future__ import annotations

import hashlib
import os
import pickle
from dataclasses import dataclass, field
from pathlib import Path

from geosim import __version__
from geosim.errors import CheckpointError

#: File name of the checkpoint inside a run's folder.
CHECKPOINT_NAME = "checkpoint.pkl"
#: Bumped when the layout of :class:`Checkpoint` changes incompatibly.
FORMAT = 2  # 2: FEState.shell_ref (the lining's reference at activation)


def scene_hash(scene_toml: str) -> str:
    """SHA-256 (hex) of the resolved scene's TOML text."""
    return hashlib.sha256(scene_toml.encode("utf-8")).hexdigest()


@dataclass
class Checkpoint:
    """The state of a staged run between two stages.

    Attributes
    ----------
    scene_hash : str
        :func:`scene_hash` of the resolved scene the run was started with.
    next_stage : int
        Index (in ``stage_steps(scene)``) of the first stage not yet run.
    tm : TunnelModel
        The model after the stages before ``next_stage``.
    snapshots : list of StageSnapshot
        What the results file keeps of each stage done.
    lines : list of dict
        The summary line of each stage done.
    status : {"running", "not_converged", "complete"}
        ``not_converged``: the stage before ``next_stage`` ran out of steps and the run
        stopped there.
    note : str
        Why the run stopped, when it did.
    frame : tuple or None
        What the results are laid out on, (ResultsLayout, surface line, probe nodes), made
        from the mesh before the first stage (the initial stage of a coupled run moves the
        mesh's reference by the settlement): a resumed run writes the same coordinates.
    partial : dict or None
        The stage ``next_stage`` part-done (a ``relax`` excavation between two of its
        releases, :func:`geosim.stages.tunnel.stage_excavate`): ``tm`` is then the model
        at that point, and the stage goes on from there.
    """

    scene_hash: str
    next_stage: int
    tm: object
    snapshots: list = field(default_factory=list)
    lines: list = field(default_factory=list)
    status: str = "running"
    note: str = ""
    frame: tuple | None = None
    partial: dict | None = None
    geosim_version: str = __version__
    format: int = FORMAT


def checkpoint_path(directory: str | Path) -> Path:
    """Where the checkpoint of the run in ``directory`` lives."""
    return Path(directory) / CHECKPOINT_NAME


def save_checkpoint(path: str | Path, ckpt: Checkpoint) -> Path:
    """Pickle ``ckpt`` to a temporary file beside ``path``, flush it to disk, rename it.

    A process killed at any moment leaves the previous complete checkpoint or none.
    """
    from geosim.mesh.io import atomic_path

    path = Path(path)
    with atomic_path(path, suffix=".tmp") as tmp:
        with open(tmp, "wb") as f:
            try:
                pickle.dump(ckpt, f, protocol=pickle.HIGHEST_PROTOCOL)
            except (pickle.PicklingError, TypeError, AttributeError) as exc:
                # A member that does not pickle (a numba-typed container, a closure) is a
                # bug of the model, not of the user: say which.
                raise CheckpointError(f"{path}: the model cannot be checkpointed ({exc})") \
                    from exc
            f.flush()
            os.fsync(f.fileno())
    return path


def load_checkpoint(path: str | Path, expected_hash: str) -> Checkpoint | None:
    """Read the checkpoint at ``path``; None if there is none.

    Raises
    ------
    CheckpointError
        The file is not a readable geosim checkpoint, or it was written for another scene
        (``expected_hash`` differs).
    """
    path = Path(path)
    if not path.exists():
        return None
    try:
        with open(path, "rb") as f:
            ckpt = pickle.load(f)
    except Exception as exc:  # unpickling raises many kinds: say it once, plainly
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(exc).__name__}); "
                              "run without --resume to start over") from exc
    if not isinstance(ckpt, Checkpoint) or getattr(ckpt, "format", None) != FORMAT:
        raise CheckpointError(f"{path}: not a geosim checkpoint of this version; run without "
                              "--resume to start over")
    if ckpt.scene_hash != expected_hash:
        raise CheckpointError(f"{path}: written for a different scene (scene hash "
                              f"{ckpt.scene_hash[:12]}, this scene {expected_hash[:12]}); "
                              "run without --resume to start over")
    return ckpt
