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
