"""Suite-wide set-up.

Ctrl-C, restored: a shell starts a background job (``make test &``, ``nohup``, some CI runners)
with SIGINT ignored, every process it starts inherits that, and Python then leaves SIGINT
ignored instead of raising KeyboardInterrupt; the Ctrl-C tests' ``sgxcs`` processes would run on
after their SIGINT. The test process takes Python's own handler back, so every process it starts
begins with SIGINT at its default (a handler is reset on exec; only an ignored signal is
inherited) and Python installs its KeyboardInterrupt there as it does in a terminal.
"""

from __future__ import annotations

import signal

if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
