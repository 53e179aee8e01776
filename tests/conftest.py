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


def _bench_refuses(name: str, args: list[str], words: str, out, capsys) -> None:
    from pathlib import Path

    try:
        code = _load_bench(name).main([*args, "--out", str(out)])
    except SystemExit as e:
        code = e.code
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], err
    assert not Path(out).exists()


@pytest.fixture(scope="session")
def bench_refuses():
    """Runs a script of bench/ (its main, with these arguments) and checks that it refuses
    the input: one line on stderr holding `words`, exit 2, nothing written to `out`:
    ``bench_refuses("bench_robustness", ["--seeds", "x"], "invalid literal", out, capsys)``."""
    return _bench_refuses
