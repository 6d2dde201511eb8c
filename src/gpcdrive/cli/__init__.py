"""The ``gpcdrive`` command line (click). Each command lives in its own module."""
