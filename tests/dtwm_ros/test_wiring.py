"""The node's input callbacks on a stand-in node (no DDS): a refused task is logged at most
every 10 s and counted in the diagnostics."""

from __future__ import annotations

from types import SimpleNamespace

from dtwm_data import keys
from dtwm_data.window import StreamWindow, WindowConfig
from dtwm_ros import wiring as W
from dtwm_ros.health import Health
from dtwm_ros.predictor_node import PredictorNode


class StandIn:
    """What ``on_task`` touches of a PredictorNode, with PredictorNode's own ``log_limited``."""

    log_limited = PredictorNode.log_limited

    def __init__(self):
        self.window = StreamWindow(WindowConfig(task="pick up the cup"))
        self.task_from_topic = False
        self.resolved_topics = {keys.TOPIC_TASK: "/robot1/task"}
        self._log_times: dict[str, float] = {}
        self.logged: list[str] = []

    def get_logger(self):
        return SimpleNamespace(warning=self.logged.append)


def test_an_over_long_task_is_refused_logged_once_per_10_s_and_counted():
    node = StandIn()
    too_long = "x" * (keys.MAX_TASK_CHARS + 1)
    for _ in range(3):
        W.on_task(node, SimpleNamespace(data=too_long))
    assert len(node.logged) == 1  # rate-limited
    line = node.logged[0]
    assert line.startswith("/robot1/task: task of 2049 characters refused (at most 2048)")
    assert "previous task is kept" in line
    assert node.window.counters()["task/too_long"] == 3
    assert not node.task_from_topic  # the `task` parameter still applies
    health = Health(clean_s=5.0)
    assert health.observe_counters(node.window.counters()) == ["task/too_long"]
    assert health.counts() == {"window/task/too_long": 3}  # -> fault/window/task/too_long
    W.on_task(node, SimpleNamespace(data="wipe the table"))
    assert node.task_from_topic and len(node.logged) == 1
