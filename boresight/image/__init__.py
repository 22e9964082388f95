"""Images: synthetic target rendering, target candidates and sub-pixel centres, intrinsic calibration."""
