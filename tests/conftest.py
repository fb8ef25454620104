"""Test session setup: SB3's loggers write into one temporary folder, removed when the session ends."""

import atexit
import os
import shutil
import tempfile

# Every ``learn`` without a logger calls SB3's ``configure``, which makes an empty ``SB3-<time>`` folder in the
# system's temporary directory unless ``SB3_LOGDIR`` names one: the suite would leave about a thousand of them.
if "SB3_LOGDIR" not in os.environ:
    os.environ["SB3_LOGDIR"] = tempfile.mkdtemp(prefix="sb3_mawb-tests-")
    atexit.register(shutil.rmtree, os.environ["SB3_LOGDIR"], True)
