"""The 8-joint upper body: joint order, bones and the colours every figure uses."""

JOINTS = (
    "nose",
    "neck",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
)
NOSE, NECK, R_SHOULDER, R_ELBOW, R_WRIST, L_SHOULDER, L_ELBOW, L_WRIST = range(8)
N_JOINTS = len(JOINTS)

# (parent, child) pairs, drawn in this order.
BONES = (
    (NECK, NOSE),
    (NECK, R_SHOULDER),
    (R_SHOULDER, R_ELBOW),
    (R_ELBOW, R_WRIST),
    (NECK, L_SHOULDER),
    (L_SHOULDER, L_ELBOW),
    (L_ELBOW, L_WRIST),
)

# One colour per side, the same in every figure and video so methods compare side by side.
SIDE_COLOURS = {"right": "#d62728", "left": "#1f77b4", "centre": "#444444"}


def bone_side(bone: tuple[int, int]) -> str:
    """Which side ('right', 'left' or 'centre') a bone belongs to, for its colour."""
    child = bone[1]
    if child in (R_SHOULDER, R_ELBOW, R_WRIST):
        return "right"
    if child in (L_SHOULDER, L_ELBOW, L_WRIST):
        return "left"
    return "centre"
