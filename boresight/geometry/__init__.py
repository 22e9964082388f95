"""Geometry: geodesy (WGS-84, ECEF, NED), attitude (3-2-1 Euler angles, quaternions), time scales, magnetic
declination and the camera model. Pure functions on arrays; imports nothing of boresight but errors."""
