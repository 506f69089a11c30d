"""PD gains and torque limits per body role (the paper's table in DESIGN.md)."""

KP = {  # N m / rad; kd = kp / 10
    "hip": 500, "thigh": 500, "shin": 500, "foot": 400, "spine": 1000, "neck": 200, "head": 200,
    "clavicle": 400, "upperarm": 400, "forearm": 300, "hand": 100, "pelvis": 1000,
}
TORQUE_LIMIT = {  # N m, within the paper's 50-200
    "hip": 200, "thigh": 200, "shin": 150, "foot": 100, "spine": 200, "neck": 50, "head": 50,
    "clavicle": 100, "upperarm": 100, "forearm": 60, "hand": 50, "pelvis": 200,
}


def gains(role, scale=1.0, torque_scale=1.0):
    """(kp, kd, torque limit) for a body role: kp, kd (N m / rad, N m s / rad) times `scale`,
    the limit (N m) times `torque_scale`."""
    kp = KP.get(role, 300) * scale
    return kp, kp / 10.0, float(TORQUE_LIMIT.get(role, 100)) * torque_scale
