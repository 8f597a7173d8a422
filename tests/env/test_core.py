"""The simulation core: the parallel env's episodes are those recorded before it existed."""

from __future__ import annotations

import numpy as np
import pytest

from .episodes import DATA, STREAMS, record_stream


@pytest.mark.parametrize("stream", STREAMS, ids=[s[0] for s in STREAMS])
def test_the_episodes_are_those_recorded_before_the_core(stream: tuple) -> None:
    name, kwargs, actions, seed, steps = stream
    recorded = np.load(DATA)
    now = record_stream(kwargs, actions, seed, steps)
    for key, value in now.items():
        before = recorded[f"{name}/{key}"]
        assert value.shape == before.shape, key
        if value.dtype == np.bool_:
            np.testing.assert_array_equal(value, before, err_msg=key)
        else:
            np.testing.assert_allclose(value, before, rtol=0, atol=1e-9, err_msg=key)
