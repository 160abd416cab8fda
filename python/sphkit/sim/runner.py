"""``sphkit run PARAMS.toml``: a simulation driven by a parameter file, writing snapshots, restart
files, ``statistics.csv``, ``run.log`` and ``used_parameters.toml`` to its output folder.

Order of work: every parameter is checked, the output folder is checked (writable, not another
run's unless ``overwrite``), the initial conditions are read, and only then does the run start.
Each step that would cross a snapshot time is shortened to land on it. Restart files are written
every ``[restart] interval_seconds`` of wall-clock time, at the end, and on SIGINT or SIGTERM
(after the step in progress), after which the run stops with a message saying how to resume.
"""

from __future__ import annotations

import os
import signal
import sys
import time as _time
from dataclasses import dataclass
from pathlib import Path

from ..io import params as P
from ..io.atomic import atomic_path
from ..io.restart import (
    RestartError,
    read_restart,
    read_restart_part,
    write_restart,
    write_restart_parts,
)
from ..io.swift import write_snapshot, write_snapshot_parts
from .progress import progress_bar
from .statistics import Log, Statistics, block_share, diagnostics_row

RESTART_DIR = "restart"


class RunError(ValueError):
    """A run that cannot start or continue; the message says why and what to do."""


@dataclass
class RunResult:
    """What a run did: its simulation, the output folder, and how it ended."""

    sim: object
    output: Path
    snapshots: list
    stopped_by: int | None = None
    summary: str = ""


def output_files(output: Path, basename: str) -> list[Path]:
    """The files of a run in ``output`` (snapshots, restarts, record)."""
    found = sorted(output.glob(f"{basename}_[0-9][0-9][0-9][0-9].hdf5"))
    found += sorted(output.glob(f"{basename}_[0-9][0-9][0-9][0-9].*.hdf5"))  # MPI parts
    for name in ("used_parameters.toml", "statistics.csv", "run.log"):
        if (output / name).exists():
            found.append(output / name)
    found += sorted((output / RESTART_DIR).glob("restart_*.h5"))
    found += sorted((output / RESTART_DIR).glob("restart_*.h5.*"))
    return found


def check_output(params: dict, restart: bool, overwrite: bool) -> Path:
    """The output folder, created and checked writable; refuse another run's output unless
    ``overwrite`` (which removes it) or ``restart``."""
    output = P.resolve(params, params["run"]["output_dir"])
    basename = params["snapshots"]["basename"]
    if output.exists() and not output.is_dir():
        raise RunError(f"[run] output_dir: {output} exists and is not a folder")
    try:
        (output / RESTART_DIR).mkdir(parents=True, exist_ok=True)
        probe = output / f".sphkit-write-test-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise RunError(f"[run] output_dir: cannot write to {output} ({exc.strerror})") from None
    # temporary files of a run killed while writing (atomic writes rename only complete files)
    for folder in (output, output / RESTART_DIR):
        for stale in folder.glob(".*.tmp"):
            stale.unlink()
    existing = output_files(output, basename)
    if restart:
        return output
    if existing and not overwrite:
        names = ", ".join(p.name for p in existing[:3]) + (", ..." if len(existing) > 3 else "")
        raise RunError(
            f"[run] output_dir: {output} holds another run's output ({names}); use --overwrite "
            "to replace it, --restart to continue it, or another output_dir"
        )
    for p in existing:
        p.unlink()
    return output


def newest_restart(output: Path) -> Path:
    """The newest restart file in ``output`` (by step number in its name)."""
    files = sorted((output / RESTART_DIR).glob("restart_*.h5"))
    if not files:
        raise RunError(f"--restart: no restart file in {output / RESTART_DIR}")
    return files[-1]


def read_ics(params: dict):
    """The IC file of ``[initial_conditions] file`` read (None for a built-in problem)."""
    from ..io.snapshot import load

    ics = params["initial_conditions"]
    if "file" not in ics:
        return None
    kernel = params["scheme"].get("kernel", "cubic_spline")
    return load(P.resolve(params, ics["file"]), kernel=kernel, periodic=ics["periodic"])


def build_simulation(params: dict, snap=None):
    """The simulation of ``[initial_conditions]`` (``snap``: its IC file, read) and
    ``[scheme]``; fills in the scheme the simulation uses."""
    from .. import problems
    from .simulation import Simulation

    ics, scheme = params["initial_conditions"], dict(params["scheme"])
    kernel = scheme.pop("kernel", "cubic_spline")
    threads = params["run"]["threads"]
    if "problem" in ics:
        args = {k: v for k, v in ics.items() if k in P.PROBLEM_ARGS[ics["problem"]]}
        make = getattr(problems, ics["problem"])
        sim = make(**args, kernel=kernel, **scheme)
        sim.threads = threads
    else:
        snap = snap if snap is not None else read_ics(params)
        sim = Simulation.from_fields(
            snap.fields,
            boxsize=snap.boxsize,
            origin=snap.origin,
            time=snap.time,
            kernel=kernel,
            threads=threads,
            **scheme,
        )
    params["scheme"] = {"kernel": sim.kernel, **sim.scheme}
    return sim


class Runner:
    """One run of a parameter file; :meth:`run` does it."""

    def __init__(
        self,
        params_path,
        overrides=(),
        restart=False,
        overwrite=False,
        progress=None,
        stop_after_steps=None,
        comm=None,
    ):
        """``stop_after_steps``: send this process SIGINT after that many steps (to test the
        interruption and restart path deterministically). ``comm``: an MPI communicator of
        more than one rank runs the simulation decomposed (:mod:`sphkit.mpi`); rank 0 writes
        every file and prints, all ranks take every decision together."""
        self.comm = comm
        self.root = comm is None or comm.rank == 0
        self.params_path = Path(params_path)
        self.stop_after_steps = stop_after_steps
        self.params = P.read_params(self.params_path, list(overrides))
        scheme = {k: v for k, v in self.params["scheme"].items() if k != "kernel"}
        from .. import _core
        from ..kernels import Kernel
        from .simulation import _core_options

        try:
            _core.check_scheme(_core_options(scheme))
        except ValueError as exc:
            raise P.ParameterError(f"{self.params_path}: [scheme] {exc}") from None
        kernel = self.params["scheme"].get("kernel", "cubic_spline")
        if not Kernel(kernel, 3).has_gradient:
            raise P.ParameterError(
                f"{self.params_path}: [scheme] kernel: {kernel} cannot be used for forces (its "
                "gradient vanishes inside the support); choose e.g. cubic_spline"
            )
        self.restart, self.progress = restart, progress if self.root else False
        self._ics = None if restart else read_ics(self.params)
        self.output = self._collective(lambda: check_output(self.params, restart, overwrite))
        self.stop_signal: int | None = None

    def _collective(self, f):
        """``f()`` on rank 0 only (it writes), its result or its error on every rank."""
        if self.comm is None:
            return f()
        outcome = None
        if self.root:
            try:
                outcome = (True, f())
            except (RunError, P.ParameterError) as exc:
                outcome = (False, exc)
        ok, value = self.comm.bcast(outcome, root=0)
        if not ok:
            raise value
        return value

    def _decomposed(self, sim):
        """``sim`` itself, or its decomposition over ``comm``."""
        if self.comm is None:
            return sim
        from ..mpi import Simulation as Decomposed

        return Decomposed.from_serial(sim, self.comm)

    def _read_restart(self, path: Path, threads: int):
        """The run a restart file holds, decomposed over ``comm`` where there is one: a file
        in as many parts as ranks is read a part per rank, any other merged."""
        if self.comm is not None:
            from ..mpi import Simulation as Decomposed

            part = read_restart_part(path, self.comm.rank, self.comm.size, threads=threads)
            if part is not None:
                local, global_id, driver = part
                return Decomposed.from_part(local, global_id, self.comm), driver
        sim, driver = read_restart(path, threads=threads)
        return self._decomposed(sim), driver

    def _view(self, sim):
        """What the snapshot and restart writers take (collective under MPI)."""
        return sim if self.comm is None else sim.serial_view()

    # ----------------------------------------------------------------------------------------
    def _start(self):
        """Fresh start or restart: the simulation and the driver's state."""
        threads = self.params["run"]["threads"]
        if self.restart:
            path = newest_restart(self.output)
            try:
                sim, driver = self._read_restart(path, threads)
            except RestartError as exc:
                older = sorted((self.output / RESTART_DIR).glob("restart_*.h5"))[:-1]
                hint = (
                    f"; an older one is {older[-1].name}: delete {path.name} to use it"
                    if older
                    else ""
                )
                raise RunError(f"--restart: {exc}{hint}") from None
            used = driver["params"]
            changed = P.physics_differences(used, P.public(self.params))
            if changed:
                raise RunError(
                    "--restart: the parameter file changes the physics of the run it continues: "
                    + "; ".join(changed)
                )
            self.params["scheme"] = used["scheme"]
            driver["restart_file"] = path.name
            return sim, driver
        sim = self._decomposed(build_simulation(self.params, self._ics))
        if self.root:
            with atomic_path(self.output / "used_parameters.toml") as tmp:
                tmp.write_text(P.to_toml(self.params))
        d = sim._core.last_diagnostics()
        driver = {
            "snapshot_index": 0,
            "stats_rows": 0,
            "wall": 0.0,
            "cpu": 0.0,
            "energy0": d[3] + d[4],
            "updates0": sim.updates,
            "block_updates": 0.0,
        }
        return sim, driver

    def _handle(self, signum, frame) -> None:
        self.stop_signal = signum

    def run(self) -> RunResult:
        """Run to ``[run] t_end`` (or until SIGINT / SIGTERM)."""
        log = Log(self.output / "run.log", echo=None) if self.root else _Quiet()
        old = {s: signal.signal(s, self._handle) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            return self._run(log)
        finally:
            for s, handler in old.items():
                signal.signal(s, handler)

    def _run(self, log: Log) -> RunResult:
        from .. import __version__

        params = self.params
        sim, driver = self._start()
        t_end = params["run"]["t_end"]
        times = P.snapshot_times(params)
        basename, precision = params["snapshots"]["basename"], params["snapshots"]["precision"]
        interval = params["restart"]["interval_seconds"]
        toml = P.to_toml(params)
        if not self.restart:
            driver["params"] = P.public(params)
        if self.root:
            stats = Statistics(self.output / "statistics.csv", rows=driver["stats_rows"])
        else:
            stats = _Quiet()
        wall0, cpu0 = _time.perf_counter() - driver["wall"], _time.process_time() - driver["cpu"]
        last_restart = _time.perf_counter()
        written = []
        say = print if self.root else _Quiet()
        echo = print if self.root else _Quiet()
        what = "restarted from " + driver["restart_file"] if self.restart else "started"
        log(
            f"sphkit {__version__} {what}: {self.params_path}, {sim.n} particles in {sim.dim}D, "
            f"kernel {sim.kernel}, t = {sim.time:.6g} -> {t_end:.6g}, output {self.output}",
        )
        ranks = f" on {self.comm.size} MPI ranks" if self.comm is not None else ""
        echo(
            f"sphkit {__version__}: {sim.n} particles in {sim.dim}D{ranks}, {what}; output "
            f"{self.output}"
        )

        def snapshot(index: int) -> None:
            path = self.output / f"{basename}_{index:04d}.hdf5"
            what = dict(
                params=driver["params"],
                params_toml=toml,
                units=params["units"],
                precision=precision,
            )
            if self.comm is not None and params["snapshots"]["distributed"]:
                # each rank its part, rank 0 the virtual datasets over them (collective)
                write_snapshot_parts(path, sim, self.comm, **what)
            else:
                view = self._view(sim)
                if self.root:
                    write_snapshot(path, view, **what)
            written.append(path)
            log(f"snapshot {path.name} at t = {sim.time:.6g} (step {sim.steps})", echo=False)
            say(f"wrote {path.name} at t = {sim.time:.6g}")

        def restart_file() -> Path:
            stats.flush()
            driver["stats_rows"] = stats.rows
            driver["wall"] = _time.perf_counter() - wall0
            driver["cpu"] = _time.process_time() - cpu0
            path = self.output / RESTART_DIR / f"restart_{sim.steps:010d}.h5"
            if self.comm is not None and params["restart"]["distributed"]:
                write_restart_parts(path, sim, self.comm, driver)  # collective
            else:
                view = self._view(sim)
                if self.root:
                    write_restart(path, view, driver)
            if self.root:
                keep = params["restart"]["keep"]
                for old in sorted((self.output / RESTART_DIR).glob("restart_*.h5"))[:-keep]:
                    for part in old.parent.glob(old.name + ".*"):
                        part.unlink()
                    old.unlink()
            log(f"restart file {path.name} at t = {sim.time:.6g} (step {sim.steps})", echo=False)
            return path

        index = driver["snapshot_index"]
        if not self.restart:
            # snapshots due at the start: the initial state (t = 0 or the IC file's time)
            while index < len(times) and times[index] <= sim.time:
                if times[index] == sim.time:
                    snapshot(index)
                index += 1
            driver["snapshot_index"] = index
        taken = 0
        individual = sim.scheme.get("timesteps") == "individual"
        with progress_bar(sim.time, t_end, enabled=self.progress) as bar:
            say = bar.write if self.root else _Quiet()
            while sim.time < t_end and not self._stopping():
                target = times[index] if index < len(times) else t_end
                t_before, updates_before = sim.time, sim.updates
                sim._core.advance_to(target, 1)
                taken += 1
                if taken == self.stop_after_steps:
                    signal.raise_signal(signal.SIGINT)
                if individual:  # the bins the particles are in
                    hist = sim._core.bin_counts()
                else:  # the bins their own steps would give, and what block steps would cost
                    hist = sim._core.bin_histogram()
                    driver["block_updates"] += block_share(hist)
                wall = _time.perf_counter() - wall0
                active = sim.updates - updates_before
                stats.append(diagnostics_row(sim, sim.time - t_before, wall, hist, active))
                bar.show(sim.time, sim.steps, sim.dt)
                if index < len(times) and sim.time >= target:
                    snapshot(index)
                    index += 1
                    driver["snapshot_index"] = index
                if self._agreed(_time.perf_counter() - last_restart >= interval):
                    restart_file()
                    last_restart = _time.perf_counter()
        path = restart_file()
        stats.close()
        if self.comm is not None:
            self.stop_signal = self.comm.bcast(self.stop_signal, root=0)
            driver["cpu"] = self.comm.allreduce(driver["cpu"])
        if self.stop_signal is not None:
            name = signal.Signals(self.stop_signal).name
            message = (
                f"stopped by {name} at t = {sim.time:.6g} (step {sim.steps}); restart file "
                f"{path}; continue with: sphkit run {self.params_path} --restart"
            )
            log(message, echo=False)
            if self.root:
                print(f"sphkit: {message}", file=sys.stderr)
            return RunResult(sim, self.output, written, stopped_by=self.stop_signal)
        summary = self._summary(sim, driver)
        log(summary, echo=False)
        echo(summary)
        return RunResult(sim, self.output, written, summary=summary)

    def _stopping(self) -> bool:
        """Whether a signal asks to stop (on any rank: all stop together)."""
        return self._agreed(self.stop_signal is not None, any_rank=True)

    def _agreed(self, flag: bool, any_rank: bool = False) -> bool:
        """``flag`` as rank 0 sees it (``any_rank``: true on any rank), the same on all."""
        if self.comm is None:
            return flag
        if any_rank:
            return self.comm.allreduce(bool(flag), op=_lor())
        return self.comm.bcast(bool(flag), root=0)

    def _summary(self, sim, driver) -> str:
        d = sim._core.last_diagnostics()
        energy = d[3] + d[4]
        e0 = driver["energy0"]
        err = (energy - e0) / abs(e0) if e0 else float("nan")
        updates = sim.updates - driver["updates0"]
        cpu, wall = driver["cpu"], driver["wall"]
        per = cpu / updates * 1e6 if updates else float("nan")
        block = driver.get("block_updates", 0.0)
        ranks = "" if self.comm is None else f" (all {self.comm.size} ranks)"
        done = (
            f"done: t = {sim.time:.6g}, {sim.steps} steps, {updates} particle updates, "
            f"wall {wall:.1f} s, CPU{ranks} {cpu:.1f} s, {per:.2f} us CPU per particle update, "
            f"energy error {err:+.2e}"
        )
        if sim.scheme.get("timesteps") == "individual":  # the updates above are the real ones
            return done
        return done + f"; block time steps would need ~{block:.3g} updates"


class _Quiet:
    """Log, statistics and printing of the ranks other than 0: nothing."""

    rows = 0

    def __call__(self, *args, **kwargs) -> None:
        pass

    def append(self, row) -> None:
        pass

    def flush(self) -> None:
        pass

    def close(self) -> None:
        pass


def _lor():
    from mpi4py import MPI

    return MPI.LOR


def mpi_world():
    """MPI's world communicator when this process is one of several ranks (launched by
    mpiexec), else None. mpi4py is imported only when a launcher's variables say so."""
    launched = any(
        k in os.environ for k in ("PMI_SIZE", "PMI_RANK", "OMPI_COMM_WORLD_SIZE", "PMIX_RANK")
    )
    if not launched and "mpi4py" not in sys.modules:
        return None
    try:
        from mpi4py import MPI
    except ImportError:
        raise RunError(
            "sphkit run was started by an MPI launcher but mpi4py is missing: pip install "
            "'sphkit[mpi]'"
        ) from None
    world = MPI.COMM_WORLD
    return world if world.size > 1 else None
