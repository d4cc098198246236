"""The jobs: one module per thing a user runs, each stringing library steps together.

Each job is a plain function with keyword-only options that returns a
frozen result object; the command line (:mod:`drivefreq.cli`) parses its
options, calls one and prints what the result says.

- :mod:`.axes` — the axes (presets and a user's file) and the one place that
  maps an axis and a structure name to a model (``drivefreq axes``);
- :mod:`.model` — :func:`model_summary` (``drivefreq model``);
- :mod:`.measure` — :func:`simulate_test`, :func:`measure_to_file`
  (``drivefreq measure``);
- :mod:`.frf` — :func:`frf_to_file` (``drivefreq frf``);
- :mod:`.comparison` — :func:`compare`, :func:`compare_files`
  (``drivefreq compare``);
- :mod:`.bode` — :func:`bode_report`, :func:`bode_to_file`, the main job
  (``drivefreq bode``), with its embedded defaults in :mod:`.defaults`;
- :mod:`.sidf` — :func:`sidf_map` (``drivefreq sidf``);
- :mod:`.loop` — :func:`loop_job` (``drivefreq loop``), on :mod:`.loop_design`
  (:func:`loop_design`), with the report's "next steps" in :mod:`.next_steps`;
- :mod:`.fleet` — :func:`fleet_run` (``drivefreq fleet``), the items of a
  manifest on Dask; :mod:`.fleet_sim` — :func:`fleet_sim` (``drivefreq
  fleet-sim``), a simulated fleet.

Importing this package does not import the report package (matplotlib,
jinja2), Dask or pyarrow: the jobs that need them import them when they run.
"""

from .axes import STRUCTURES, axis_lines, axis_model, axis_table, linear_effects, resolve_axis
from .bode import BodeJob, StageTime, StageTimer, bode_model, bode_report, bode_to_file
from .comparison import Comparison, compare, compare_files, compare_model, read_frf_files
from .defaults import DEFAULT_DESCRIBING, DEFAULT_TEST, DESCRIBING_BAND, default_describing, default_measurement
from .fleet import DEFAULT_MARGIN, INSTALL_HINT, FleetJob, analyse_item, fleet_item, fleet_run
from .fleet_sim import SIM_AXES, FleetSimJob, fleet_sim
from .frf import FrfJob, frf_summary, frf_to_file
from .loop import LoopJob, loop_job
from .loop_design import DEFAULT_DELAY_S, DEFAULT_PHASE_MARGIN_DEG, LoopDesign, loop_design
from .measure import MeasureJob, default_sensors, measure_to_file, simulate_test
from .model import ModelSummary, model_summary
from .next_steps import next_steps
from .sidf import SidfJob, sidf_map

__all__ = [
    "STRUCTURES",
    "axis_table",
    "axis_lines",
    "resolve_axis",
    "axis_model",
    "linear_effects",
    "model_summary",
    "ModelSummary",
    "simulate_test",
    "default_sensors",
    "measure_to_file",
    "MeasureJob",
    "frf_to_file",
    "frf_summary",
    "FrfJob",
    "compare",
    "compare_model",
    "compare_files",
    "read_frf_files",
    "Comparison",
    "bode_report",
    "bode_model",
    "bode_to_file",
    "BodeJob",
    "StageTimer",
    "StageTime",
    "default_measurement",
    "default_describing",
    "DEFAULT_TEST",
    "DEFAULT_DESCRIBING",
    "DESCRIBING_BAND",
    "sidf_map",
    "SidfJob",
    "loop_design",
    "loop_job",
    "DEFAULT_DELAY_S",
    "DEFAULT_PHASE_MARGIN_DEG",
    "LoopDesign",
    "LoopJob",
    "next_steps",
    "fleet_run",
    "fleet_item",
    "analyse_item",
    "FleetJob",
    "INSTALL_HINT",
    "DEFAULT_MARGIN",
    "fleet_sim",
    "FleetSimJob",
    "SIM_AXES",
]
