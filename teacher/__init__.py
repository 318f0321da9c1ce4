"""The INASY teacher: a controller that learns navigation by classical conditioning (DAC)."""

from teacher.inasy import Inasy, reflex_only
from teacher.io import TEACHER_FORMAT, TEACHER_VERSION, TeacherFileError, load_teacher, save_teacher
from teacher.params import InasyParams

__all__ = ["Inasy", "InasyParams", "TEACHER_FORMAT", "TEACHER_VERSION", "TeacherFileError",
           "load_teacher", "reflex_only", "save_teacher"]
