"""Turn SIGTERM / SIGINT into a flag the training loop polls (graceful stop).

The first signal sets the flag and puts the previous handler back, so a second SIGTERM
kills at once and a second Ctrl-C raises KeyboardInterrupt: a stuck job can still be
stopped, and the checkpoint of the last completed iteration is on disk either way.
Signal handlers can only be installed from the main thread; elsewhere this is a plain
flag (set it with .set()).
"""
import signal
import threading


class StopFlag:
    def __init__(self, signals=(signal.SIGTERM, signal.SIGINT)):
        self.signals, self.signum, self._event, self._prev = signals, None, threading.Event(), {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for s in self.signals:
                self._prev[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc):
        for s, prev in self._prev.items():
            signal.signal(s, prev)
        self._prev.clear()
        return False

    def _handle(self, signum, frame):
        self.signum = signum
        self._event.set()
        if signum in self._prev:
            signal.signal(signum, self._prev.pop(signum))

    def set(self):
        self._event.set()

    def is_set(self):
        return self._event.is_set()
