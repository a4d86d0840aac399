import os
import sys

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)  # so tests can import examples/ (examples are tested code)
