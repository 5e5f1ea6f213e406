"""Model identification by least squares from logged single-DOF runs (Indiveri 2004 pp. 64-80,
Unit 02 "Model Identification"): direct and integral methods, the standard and eta models,
parameter statistics and the thruster static map. Entry points: :func:`identify`,
:func:`pool`, :func:`fit_thruster_map`, loaders :func:`load_csv` / :func:`load_log`.
"""
from marine_sim.identification.data import Experiment, load_csv, make_experiment, validate
from marine_sim.identification.errors import IdentificationError
from marine_sim.identification.models import Identification, identify, pool, simulate
from marine_sim.identification.thruster_map import ThrusterMap, fit_thruster_map

__all__ = ["Experiment", "Identification", "IdentificationError", "ThrusterMap",
           "fit_thruster_map", "identify", "load_csv",
           "make_experiment", "pool", "simulate", "validate"]
