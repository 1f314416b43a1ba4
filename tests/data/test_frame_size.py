"""The frames-size spec shared by the node's ``frames_size`` and ``dtwm predict --frames-size``."""

import pytest

from dtwm_data.frame_size import frames_hw


def test_each_spec_names_its_size():
    assert frames_hw("model", (480, 640), (144, 192)) is None
    assert frames_hw("checkpoint", (480, 640), (144, 192)) == (144, 192)
    assert frames_hw("checkpoint", (480, 640), None) is None  # a checkpoint naming none: the model's
    assert frames_hw("camera", (480, 640)) == (480, 640)
    assert frames_hw("192x256", (480, 640)) == (192, 256)
    for bad in ("big", "0x256", "144 x 192", ""):
        with pytest.raises(ValueError, match="frames size"):
            frames_hw(bad, (480, 640))


def test_parse_hw_reads_rows_by_columns_only():
    from dtwm_data.frame_size import parse_hw

    assert parse_hw("144x192") == (144, 192)
    for bad in ("model", "144x", "0x192", "144 x 192"):
        with pytest.raises(ValueError, match="expected HxW"):
            parse_hw(bad)
