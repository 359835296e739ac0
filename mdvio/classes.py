"""The motion-attribute class ids every layer shares (docs/conventions.md)."""

UNSTABLE, MOVING, STATIC = 0, 1, 2
VOID = 255  # unlabelled: ignored by the loss and the scores
CLASS_NAMES = ("unstable", "moving", "static")  # index = class id
NUM_CLASSES = len(CLASS_NAMES)
