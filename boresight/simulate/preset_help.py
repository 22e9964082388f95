"""One line per simulation preset, for ``boresight simulate --help``: a module of its own, with no import,
so that the command line's parser reads it without loading numpy and the simulator
(:data:`boresight.simulate.config.PRESETS` holds the presets themselves; a test checks both name the same)."""

__all__ = ["PRESET_HELP"]

PRESET_HELP = {
    "paper": "the paper's set-up (default)",
    "two-distance": "targets at about 3 m and 8 m (the camera positions become estimable)",
    "cluttered": ("a hangar scene: target-like distractors (static and moving), a lamp, a pole, vignetting, "
                  "IR hot spots"),
    "hard": "low contrast, blur, clutter, distractors, saturation",
    "faults": "the paper's session with bad acquisitions (AHRS disturbed, RTK float, wrong target, hidden target)",
}
