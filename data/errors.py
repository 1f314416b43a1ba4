"""The base of the package's errors about one named thing: an episode's file, a clip, a bag, a
message field (``EpisodeError``, ``ClipError``, ``dtwm_bags.reader.BagError``,
``dtwm_msg_adapters.types.MessageError``)."""

from __future__ import annotations


class SubjectError(Exception):
    """An error about a named subject: ``str(err)`` is ``"<subject>: <reason>"``.

    A subclass keeps its own attributes (``EpisodeError.file``, ``MessageError.field``, ...) and
    builds ``subject`` from them; ``reason`` is the base's. Instances pickle with all their
    attributes whatever the subclass's constructor takes, so one raised in a worker process
    (``ProcessPoolExecutor``) arrives in the parent as the same error; the default pickling
    calls the class with ``args`` (the one message), which a two- or three-argument
    constructor refuses.
    """

    def __init__(self, subject: str, reason: str) -> None:
        self.subject = str(subject)
        self.reason = reason
        super().__init__(f"{self.subject}: {reason}")

    def __reduce__(self):
        return _rebuilt, (type(self), self.args, dict(self.__dict__))


def _rebuilt(cls: type, args: tuple, state: dict) -> SubjectError:
    err = cls.__new__(cls, *args)
    err.__dict__.update(state)
    return err
