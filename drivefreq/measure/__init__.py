"""Measured-style FRFs: excitation signals, a simulated test rig, FRF estimation and file I/O.

- Excitation signals (:mod:`.signals`, data object in :mod:`.excitation`): band-limited Gaussian random,
  multisine (full, odd, odd-odd grids), periodic chirp, stepped sine, impact.
- The simulated test rig (:mod:`.rig`): any drivefreq linear model,
  python-control LTI system or :class:`TimeDomainPlant`, hidden effects
  (:mod:`.plants`), sensors (:mod:`.sensors`), exact simulation.
- Estimation: Welch H1/H2/Hv with coherence and uncertainty
  (:mod:`.estimate`), the per-period estimator (:mod:`.periodic`); the noise
  of an FRF without uncertainty estimated from the FRF itself (:mod:`.noise`).
- Recordings (:mod:`.recording`), their quality (:mod:`.quality`) and files
  (:mod:`.recording_io`, :mod:`.frf_io`); files of other tools: Universal
  File Format dataset 58 (:mod:`.uff_io`) and magnitude/phase CSV
  (:mod:`.magphase_io`), read through ``read_frf``/``read_recording`` too
  (docs/file-formats.md).
- Closed-loop tests (:mod:`.closed_loop`: the drive's velocity loop on the
  rig) and their estimates (:mod:`.closed_loop_frf`: the three-channel FRF
  with the excitation as the reference, the loop's S and T).
- A test on the rig, and an FRF from a recording (:mod:`.pipeline`).
"""

from ..lti import hold_factor  # the first-order hold's factor lives with the LTI core
from .closed_loop import EXCITATION_QUANTITY, ClosedLoop
from .closed_loop_frf import LoopFRFs, loop_frfs, three_channel_frf, three_channel_periodic_frf
from .distortion import DISTORTION_NEIGHBOURS, distortion_std
from .estimate import equivalent_averages, make_window, stepped_sine_frf, welch_frf
from .excitation import Excitation, SineStep
from .frf_io import FRF_FORMAT, MAX_FRF_BYTES, format_frf, parse_frf, read_frf, write_frf
from .magphase_io import MAGPHASE_COLUMNS, format_magphase, parse_magphase, write_magphase
from .noise import estimate_noise
from .periodic import LineLevels, PeriodicFRF, periodic_frf
from .pipeline import RecordingFRF, SimulatedTest, frf_from_recording, recording_chain, run_test
from .plants import butterworth
from .quality import ChannelQuality, QualityReport, check_quality, find_held_runs, find_spikes
from .recording import Recording
from .recording_io import RECORDING_FORMAT, read_recording, write_recording
from .rig import Rig, TimeDomainPlant
from .sensors import Accelerometer, CurrentSensor, Tachometer
from .signals import impact, multisine, periodic_chirp, random_noise, stepped_sine
from .uff_io import UFF_SUFFIXES, format_uff_frf, format_uff_recording, read_uff_frf, write_uff_frf, write_uff_recording

__all__ = [
    "Excitation",
    "SineStep",
    "random_noise",
    "multisine",
    "periodic_chirp",
    "stepped_sine",
    "impact",
    "Rig",
    "TimeDomainPlant",
    "ClosedLoop",
    "EXCITATION_QUANTITY",
    "butterworth",
    "hold_factor",
    "CurrentSensor",
    "Tachometer",
    "Accelerometer",
    "welch_frf",
    "stepped_sine_frf",
    "make_window",
    "equivalent_averages",
    "periodic_frf",
    "distortion_std",
    "DISTORTION_NEIGHBOURS",
    "estimate_noise",
    "PeriodicFRF",
    "three_channel_frf",
    "three_channel_periodic_frf",
    "loop_frfs",
    "LoopFRFs",
    "LineLevels",
    "Recording",
    "read_recording",
    "write_recording",
    "RECORDING_FORMAT",
    "read_frf",
    "write_frf",
    "format_frf",
    "parse_frf",
    "FRF_FORMAT",
    "MAX_FRF_BYTES",
    "parse_magphase",
    "format_magphase",
    "write_magphase",
    "MAGPHASE_COLUMNS",
    "read_uff_frf",
    "write_uff_frf",
    "write_uff_recording",
    "format_uff_frf",
    "format_uff_recording",
    "UFF_SUFFIXES",
    "run_test",
    "SimulatedTest",
    "frf_from_recording",
    "recording_chain",
    "RecordingFRF",
    "check_quality",
    "find_spikes",
    "find_held_runs",
    "QualityReport",
    "ChannelQuality",
]
