"""``dtwm_ros.allocator.model_process_env``: huge pages for the model process, the user's own
glibc tunables kept."""

from __future__ import annotations

from dtwm_ros.allocator import HUGEPAGES, TUNABLES_ENV, model_process_env


def test_huge_pages_are_added_for_the_model_process_and_nothing_else_changes():
    env = model_process_env({"PATH": "/bin"})
    assert env == {"PATH": "/bin", TUNABLES_ENV: f"{HUGEPAGES}=1"}


def test_the_user_s_other_tunables_are_kept_beside_it():
    env = model_process_env({TUNABLES_ENV: "glibc.malloc.arena_max=1"})
    assert env[TUNABLES_ENV].split(":") == ["glibc.malloc.arena_max=1", f"{HUGEPAGES}=1"]


def test_a_user_s_own_choice_of_huge_pages_wins():
    for value in ("0", "2"):
        mine = f"glibc.malloc.arena_max=1:{HUGEPAGES}={value}"
        assert model_process_env({TUNABLES_ENV: mine})[TUNABLES_ENV] == mine


def test_the_caller_s_environment_is_not_changed():
    env = {TUNABLES_ENV: "glibc.malloc.arena_max=1"}
    model_process_env(env)
    assert env == {TUNABLES_ENV: "glibc.malloc.arena_max=1"}
