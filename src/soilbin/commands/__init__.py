"""Command-line modules: each defines ``register(app: typer.Typer)``."""
