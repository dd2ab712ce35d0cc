"""twr.identify — DC motor identification (thesis Appendix C) and its reports.

Public API::

    from twr.identify import identify_recording, run_experiment, identify, Datasheet
    res = identify_recording(Path("rig.csv"), Path("report"))   # -> Identification
    res.params["J_M"]        # {"value", "std", "unit", "shaft": "output", "method", ...}
    identify(rec, Datasheet())                                  # the analysis alone

Every parameter refers to the output shaft (``motor_side`` divides by the gear ratio).
"""

from .analysis import identify
from .result import Identification
from .data import MotorRecording, Recording, read
from .datasheet import Datasheet
from .datasheet import load as load_datasheet
from .experiment import identify_recording, run_experiment

__all__ = ["Datasheet", "Identification", "MotorRecording", "Recording", "identify", "identify_recording",
           "load_datasheet", "read", "run_experiment"]
