"""Test-session settings: results the package keeps on disk go to a folder of this session."""

from __future__ import annotations

import os
import tempfile

# the disk cache (flatbrake.disk_cache) of a test session is its own: never the user's
os.environ["FLATBRAKE_CACHE_DIR"] = tempfile.mkdtemp(prefix="flatbrake-test-cache-")
