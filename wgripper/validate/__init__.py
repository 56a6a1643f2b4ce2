"""Validation of wgripper's trials against independent reference engines (docs/protocol.md, "Validation").

``mujoco_ref`` replays wgripper's own scenarios (same objects, poses, yaw, offsets, masses and shakes) in
stock MuJoCo, with MuJoCo's own collision detection and the designed fingers built as convex pieces of
the design's field; ``crosscheck`` runs both engines on the same trials and compares labels and gains.
MuJoCo (and coacd, for non-convex objects) come with the optional extra ``validate``.
"""
