"""mocapfill: reconstruct missing markers in optical motion capture.

Implements Kucherenko, Beskow and Kjellström (2018), *A Neural Network Approach to Missing
Marker Reconstruction in Human Motion Capture*, beside the classical gap fills.
"""

from .io import MotionFileError, read_motion, write_motion
from .motion import Motion, marker_name
from .samples import sample_path

__version__ = "0.1.0"
__all__ = ["Motion", "MotionFileError", "marker_name", "read_motion", "sample_path", "write_motion", "__version__"]
