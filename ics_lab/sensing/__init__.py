"""Sensor processing (the SPC): encoders from raw readings to named condition bits.

May import: numpy, OpenCV and errors.
"""

from ics_lab.sensing.encoders import CameraFeature, Encoder, IrLevels, make_encoder

__all__ = ["Encoder", "IrLevels", "CameraFeature", "make_encoder"]
