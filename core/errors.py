"""The one error type that `core` raises for bad input."""


class MocapFormatError(ValueError):
    """A motion-capture (or config) file that cannot be read as it is.

    The message always names the file, the line (when one applies) and what is wrong,
    so that a user can open the file and fix it.
    """

    def __init__(self, path, problem, line=None):
        self.path = str(path)
        self.line = line
        self.problem = problem
        where = f"{self.path}, line {line}" if line is not None else self.path
        super().__init__(f"{where}: {problem}")


class NotAHumanoidError(MocapFormatError):
    """A skeleton that parses but cannot be built into a walking humanoid (e.g. a hand rig)."""


class JobFileError(MocapFormatError):
    """A file of a job directory (checkpoint, policy, status, progress, config) that is
    truncated, empty or not what it should be; the message names the file and the problem."""


class JobBusyError(RuntimeError):
    """A job directory that another worker process is training right now."""
