"""Test-session settings: results the package keeps on disk go to a folder of this session."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

# the disk cache (flatbrake.disk_cache) of a test session is its own: never the user's
_CACHE = tempfile.mkdtemp(prefix="flatbrake-test-cache-")
os.environ["FLATBRAKE_CACHE_DIR"] = _CACHE
atexit.register(shutil.rmtree, _CACHE, ignore_errors=True)
