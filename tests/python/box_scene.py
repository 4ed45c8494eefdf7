"""A depth frame of a box resting on a table, ray-cast exactly in numpy (no sensor noise)."""

import numpy as np

FX = FY = 525.0
CX, CY = 319.5, 239.5
WIDTH, HEIGHT = 640, 480


def box_obj(size_m) -> str:
    """An OBJ of a box whose bottom face's centre is the origin, +Z up, in millimetres."""
    sx, sy, sz = (1000 * s for s in size_m)
    corners = [(x, y, z) for z in (0, sz) for y in (-sy / 2, sy / 2) for x in (-sx / 2, sx / 2)]
    faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
    lines = [f"v {x:.3f} {y:.3f} {z:.3f}" for x, y, z in corners]
    lines += ["f " + " ".join(map(str, f)) for f in faces]
    return "\n".join(lines) + "\n"


def look_at(eye, target):
    """world_from_camera (4x4) of a camera at `eye` looking at `target`, image down = world down."""
    z = np.asarray(target, float) - np.asarray(eye, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, y, z])
    pose[:3, 3] = eye
    return pose


def render(size_m, yaw_rad, world_from_camera, table_half_m=0.6):
    """Depth in millimetres (uint16, 0 = no reading) of the box standing at the world origin,
    turned by yaw about +Z, on a table z = 0 of the given half size; and world_from_box."""
    v, u = np.mgrid[0:HEIGHT, 0:WIDTH].astype(float)
    rays_camera = np.stack([(u - CX) / FX, (v - CY) / FY, np.ones_like(u)], axis=-1)
    rotation, eye = world_from_camera[:3, :3], world_from_camera[:3, 3]
    world_from_box = np.eye(4)
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    world_from_box[:2, :2] = [[c, -s], [s, c]]
    # Rays in the box's frame: the slab test against [-sx/2, sx/2] x [-sy/2, sy/2] x [0, sz].
    box_from_world = np.linalg.inv(world_from_box)
    origin = box_from_world[:3, :3] @ eye + box_from_world[:3, 3]
    directions = rays_camera @ (box_from_world[:3, :3] @ rotation).T
    low = np.array([-size_m[0] / 2, -size_m[1] / 2, 0.0])
    high = np.array([size_m[0] / 2, size_m[1] / 2, size_m[2]])
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (low - origin) / directions
        t2 = (high - origin) / directions
    t_near = np.nanmax(np.minimum(t1, t2), axis=-1)
    t_far = np.nanmin(np.maximum(t1, t2), axis=-1)
    hits_box = (t_near <= t_far) & (t_far > 0)
    # The table: z = 0 in the world, within its square.
    directions_world = rays_camera @ rotation.T
    with np.errstate(divide="ignore", invalid="ignore"):
        t_table = -eye[2] / directions_world[..., 2]
    on_table = np.abs(eye[:2] + t_table[..., None] * directions_world[..., :2]).max(axis=-1)
    hits_table = (t_table > 0) & (on_table <= table_half_m)
    # t is the depth: the rays' camera z is 1.
    depth = np.where(hits_table, t_table, np.inf)
    depth = np.where(hits_box, np.minimum(depth, t_near), depth)
    depth_mm = np.where(np.isfinite(depth), np.round(depth * 1000), 0)
    return depth_mm.astype(np.uint16), world_from_box
