"""Frames as a Spot reports them: ``FrameTreeSnapshot`` walks, with the failing edge named.

A snapshot maps each child frame to its parent edge (``parent_frame_name`` and
``parent_tform_child``); the root has an empty parent name. Image snapshots chain the sensor to
the wrist link (``hand_color_image_sensor`` → ``arm0.link_wr1`` → … → ``body`` → ``odom`` /
``vision``) and carry no ``hand`` node; the robot-state snapshot carries ``hand`` and the wrist.
"""

from __future__ import annotations

import numpy as np

from spotlight.errors import RobotError, RobotFailure
from spotlight.geometry import Transform
from spotlight.robot.spot._sdk import transform_from_se3_proto

__all__ = ["ancestors", "hand_tform_sensor", "snapshot_transform"]


def _edges(snapshot: object) -> object:
    edges = getattr(snapshot, "child_to_parent_edge_map", None)
    if edges is None:
        raise RobotError(
            "transforms snapshot: not a FrameTreeSnapshot", failure=RobotFailure.MISSING_FRAME
        )
    return edges


def _chain(snapshot: object, frame: str) -> list[tuple[str, Transform]]:
    """``[(frame, T_parent_frame), (parent, T_grandparent_parent), …]`` up to the root.

    Raises:
        RobotError: ``MISSING_FRAME`` naming the frame or the dangling parent edge,
            ``FRAME_CYCLE`` naming the frames of a loop.
    """
    edges = _edges(snapshot)
    if frame not in edges:  # type: ignore[operator]
        raise RobotError(
            f"transforms snapshot has no frame {frame!r}", failure=RobotFailure.MISSING_FRAME
        )
    out: list[tuple[str, Transform]] = []
    seen = [frame]
    cur = frame
    while True:
        edge = edges[cur]  # type: ignore[index]
        parent = str(edge.parent_frame_name)
        if not parent:
            return out
        if parent in seen:
            loop = " -> ".join([*seen[seen.index(parent) :], parent])
            raise RobotError(
                f"transforms snapshot has a cycle: {loop}", failure=RobotFailure.FRAME_CYCLE
            )
        if parent not in edges:  # type: ignore[operator]
            raise RobotError(
                f"transforms snapshot: edge {cur!r} -> {parent!r} points to a frame the "
                "snapshot does not hold",
                failure=RobotFailure.MISSING_FRAME,
            )
        out.append((cur, transform_from_se3_proto(edge.parent_tform_child)))
        seen.append(parent)
        cur = parent


def ancestors(snapshot: object, frame: str) -> list[str]:
    """``frame`` and its ancestors in a snapshot, nearest first, the root last.

    Raises:
        RobotError: For a missing frame, a dangling edge or a cycle.
    """
    chain = _chain(snapshot, frame)
    names = [frame]
    edges = _edges(snapshot)
    for name, _ in chain:
        names.append(str(edges[name].parent_frame_name))  # type: ignore[index]
    return names


def _root_tform(snapshot: object, frame: str) -> tuple[str, np.ndarray]:
    chain = _chain(snapshot, frame)
    M = np.eye(4)
    for _, T in chain:  # nearest edge first: root_T_frame = … @ T_gp_p @ T_p_frame
        M = T.matrix @ M
    root = ancestors(snapshot, frame)[-1] if chain else frame
    return root, M


def snapshot_transform(snapshot: object, parent: str, child: str) -> Transform:
    """``T_parent_child`` from a ``FrameTreeSnapshot``, through whatever chain it holds.

    Raises:
        RobotError: ``MISSING_FRAME`` naming the absent frame or dangling edge, or saying the
            two frames lie in different trees; ``FRAME_CYCLE`` for a loop.
    """
    root_a, M_a = _root_tform(snapshot, parent)
    root_b, M_b = _root_tform(snapshot, child)
    if root_a != root_b:
        raise RobotError(
            f"transforms snapshot does not connect {parent!r} (root {root_a!r}) and {child!r} "
            f"(root {root_b!r})",
            failure=RobotFailure.MISSING_FRAME,
        )
    return Transform(np.linalg.solve(M_a, M_b))


def hand_tform_sensor(state_snapshot: object, image_snapshot: object, sensor: str) -> Transform:
    """``T_hand_sensor`` from the robot-state snapshot (``hand``) and an image's sensor chain.

    Walks the image snapshot up from ``sensor``; the first ancestor that the robot-state
    snapshot also holds and connects to ``hand`` (``arm0.link_wr1`` on a Spot, else ``body``)
    joins them: ``T_hand_sensor = T_hand_common (state) @ T_common_sensor (image)``.

    Raises:
        RobotError: ``MISSING_FRAME`` when the state has no ``hand`` or no frame is shared,
            ``FRAME_CYCLE`` for a loop in either snapshot.
    """
    state_edges = _edges(state_snapshot)
    if "hand" not in state_edges:  # type: ignore[operator]
        raise RobotError(
            "robot-state transforms snapshot has no 'hand' frame (is an arm attached?)",
            failure=RobotFailure.MISSING_FRAME,
        )
    state_root = ancestors(state_snapshot, "hand")[-1]
    for common in ancestors(image_snapshot, sensor)[1:]:
        if common in state_edges and ancestors(state_snapshot, common)[-1] == state_root:  # type: ignore[operator]
            T_hand_common = snapshot_transform(state_snapshot, "hand", common)
            T_common_sensor = snapshot_transform(image_snapshot, common, sensor)
            return Transform(T_hand_common.matrix @ T_common_sensor.matrix, "hand", sensor)
    raise RobotError(
        f"no frame of the image's chain from {sensor!r} is in the robot-state snapshot, so the "
        "hand camera cannot be related to 'hand'",
        failure=RobotFailure.MISSING_FRAME,
    )
