"""Regenerates models/ (finger and object SDFormat, convex prisms) for the paper's values.

Usage: python tools/make_models.py
"""

from drake_pinch.backends.proto_models import write_shipped_prototype
from drake_pinch.models import write_shipped_models

if __name__ == "__main__":
    for path in write_shipped_models() + write_shipped_prototype():
        print("wrote", path)
