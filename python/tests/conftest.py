# Finds the module and the CLI of the build tree (TDCTM_BUILD, default <repo>/build).
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("TDCTM_BUILD", os.path.join(ROOT, "build"))
sys.path.insert(0, os.path.join(BUILD, "python"))
TDCTM_BIN = os.path.join(BUILD, "tdctm")
