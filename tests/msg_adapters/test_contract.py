"""The contract's per-hand names (``dtwm_data.keys.per_hand``) spell ros-interfaces.md
(revision 2)'s topics, frame ids and diagnostics tasks."""

from __future__ import annotations

from dtwm_msg_adapters import contract


def test_per_hand_names_are_the_contract_spellings():
    assert contract.TOPIC_PRESSURE == {"left": "glove/left/pressure", "right": "glove/right/pressure"}
    assert contract.TOPIC_JOINTS == {"left": "hands/left/joints", "right": "hands/right/joints"}
    assert contract.PRESSURE_FRAME_ID == {"left": "left_glove", "right": "right_glove"}
    assert contract.DIAG_TASK_HAND == {"left": "left hand", "right": "right hand"}
    assert contract.hand_hardware_id("right") == "right_glove"
