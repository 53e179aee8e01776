import pytest


@pytest.fixture(scope="session")
def dataset(tmp_path_factory):
    """A small seeded synthetic dataset: letters A and I, two touches."""
    from hcvae.demonstrator import write_dataset

    out = tmp_path_factory.mktemp("demos")
    return write_dataset(
        out,
        seed=7,
        letters=("A", "I"),
        touches=("pen-short", "grinding-short"),
        letter_repetitions=6,
        touch_repetitions=3,
    )


def _load_bench(name: str):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "bench" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def load_bench():
    """Loads a script of bench/ as a module (bench/ is not a package), for testing its
    bookkeeping: ``load_bench("bench_robustness")``."""
    return _load_bench
