"""Runtime controllers: RST form and the paper's literal law, both with the limitation network."""

from gpcdrive.control.rst import RSTController, TimeDomainGPC

__all__ = ["RSTController", "TimeDomainGPC"]
