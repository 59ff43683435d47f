"""Sweeps of flights on Ray, to Parquet: ``python -m coreg.sweep SPEC.toml
--out DIR [--address ADDR]``. See :mod:`coreg.sweep.spec` for the spec,
:mod:`coreg.sweep.store` for the files, :func:`coreg.sweep.run.run`."""

from .run import run
from .spec import Job, Spec, flight_id
from .store import load
from .summary import summary

__all__ = ["Job", "Spec", "flight_id", "load", "run", "summary"]
