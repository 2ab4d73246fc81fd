"""``soilbin bench engine``: the engine benchmark (particle-steps per second, peak memory)."""

from __future__ import annotations

import typer

from soilbin.commands.options import AsJson, Threads, print_json


def register(app: typer.Typer) -> None:
    """Add the ``bench`` group."""
    bench = typer.Typer(help="Benchmarks.", no_args_is_help=True)
    app.add_typer(bench, name="bench")

    @bench.command("engine")
    def engine(
        particles: int = typer.Option(200_000, "--particles", help="particles in the bed"),
        steps: int = typer.Option(400, "--steps", help="timed steps"),
        threads: Threads = None,
        repeat: int = typer.Option(
            1,
            "--repeat",
            help="runs from the same start; the median is reported, every rate listed",
        ),
        rolling: str | None = typer.Option(
            None, "--rolling", help="rolling friction model: A or C (default: the engine's, C)"
        ),
        freeze: bool = typer.Option(
            False, "--freeze", help="freeze the soil farther than 0.15 m from the tool"
        ),
        backend: str = typer.Option("cpu", "--backend", help="engine backend: cpu or cuda"),
        as_json: AsJson = False,
    ) -> None:
        """A shank entering a settled cohesive bed (Table 3 soil, 8 mm), full contact law."""
        from soilbin.benchmark import run_engine_benchmark

        result = run_engine_benchmark(
            particles,
            steps,
            threads,
            progress=False if as_json else None,
            repeat=repeat,
            rolling_model=rolling,
            freeze=freeze,
            backend=backend,
        )
        if as_json:
            return print_json(result.to_dict())
        typer.echo(
            f"{result.particles} particles, {result.steps} steps, {result.threads} threads "
            f"({result.backend}, {result.device}): "
            f"{result.particle_steps_per_second / 1e6:.2f} M particle-steps/s; "
            f"peak memory {result.peak_memory_bytes / 2**20:.0f} MiB "
            f"({result.memory_per_particle_bytes:.0f} B/particle above start-up); "
            f"{result.contacts_per_particle:.2f} contacts/particle, "
            f"{result.neighbor_rebuilds} list rebuilds; stages {result.stage_seconds}"
            + (f"; runs {[round(r / 1e6, 2) for r in result.runs]} M" if repeat > 1 else "")
        )
