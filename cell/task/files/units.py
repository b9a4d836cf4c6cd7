"""The units files are written in, as factors to SI: converted once, where a file's value enters the model."""

MM = 1e-3  # m per mm
MS = 1e-3  # s per ms
