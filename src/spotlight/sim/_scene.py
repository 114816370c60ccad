"""Turn a :class:`~spotlight.sim.World` into triangles with per-face materials for ray casting."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from spotlight.geometry import orthonormal_basis, rotation_about_axis
from spotlight.sim._models import (
    RGB,
    Decor,
    Drawer,
    HandleElement,
    Lamp,
    Material,
    SwingDoor,
    SwitchElement,
    World,
)
from spotlight.sim._scene_parts import boundary_edges, pack_atlas
from spotlight.sim._textures import (
    MATERIAL_KINDS,
    TEXELS_PER_M,
    TILE,
    button_texture,
    decor_texture,
    knob_texture,
    material_tile,
    plate_texture,
)

__all__ = [
    "EMITS",
    "LABEL_DISTRACTOR",
    "LABEL_HANDLE",
    "LABEL_NONE",
    "LABEL_SWITCH",
    "TEXTURED",
    "Scene",
    "build_scene",
]

LABEL_NONE, LABEL_SWITCH, LABEL_HANDLE, LABEL_DISTRACTOR = 0, 1, 2, 3
_UP = np.array([0.0, 0.0, 1.0])
TEXTURED = 1  # Scene.t_flags bit: the face has an atlas texture
EMITS = 2  # Scene.t_flags bit: the triangle (or the sky) emits light

_plate_tex = lru_cache(maxsize=1024)(plate_texture)
_button_tex = lru_cache(maxsize=1024)(button_texture)
_knob_tex = lru_cache(maxsize=256)(knob_texture)
_decor_tex = lru_cache(maxsize=512)(decor_texture)


@dataclass
class Scene:
    """Triangles of a world plus per-face and per-triangle shading tables (world frame).

    Per-triangle tables have ``T + 2`` rows: row ``T`` stands for "nothing hit" (the sky),
    row ``T + 1`` for a back face (the camera is inside geometry).
    """

    raycaster: Any  # open3d.t.geometry.RaycastingScene
    tri_face: np.ndarray  # (T,) int32 face of each triangle
    face_of_tri: np.ndarray  # (T + 1,) int32 face of each triangle, -1 for "nothing hit"
    tri_point: np.ndarray  # (T, 3) float64 a vertex of each triangle
    tri_normal: np.ndarray  # (T, 3) float64 unit normal of each triangle (outwards)
    # per face
    origin: np.ndarray  # (F, 3) float64 face texture origin (top-left corner)
    u: np.ndarray  # (F, 3) float32 unit, texture column direction
    v: np.ndarray  # (F, 3) float32 unit, texture row direction (down)
    normal: np.ndarray  # (F, 3) float32 outward unit normal
    extent: np.ndarray  # (F, 2) float32 face size along u and v, metres
    tex_rect: np.ndarray  # (F, 4) int32 atlas (x0, y0, w, h); w = 0 for procedural faces
    tex_col: np.ndarray  # (F, 6) float32 atlas column = clip(a · p + b, 0, 1) · c + d
    tex_row: np.ndarray  # (F, 6) float32 atlas row, same form
    face_obj: np.ndarray  # (F,) int32 closed convex solid (box or cylinder) of each face
    atlas: np.ndarray  # (Ha, 2048, 3) float32
    # face outlines, for the adaptive ray caster
    edges: np.ndarray  # (E, 2, 3) float64 face-boundary segments (each once)
    edge_face: np.ndarray  # (I,) int32 face of each (segment, face) incidence
    edge_group: np.ndarray  # (I,) int32 segment of each incidence
    # per triangle (T + 2 rows)
    t_albedo: np.ndarray  # (T + 2, 4) float32 albedo RGB and ambient + key-light irradiance
    t_albedo_t: np.ndarray  # (3, T + 2) float32 albedo RGB (planes)
    t_base: np.ndarray  # (T + 2,) float32 ambient + key-light irradiance
    t_tile_off: np.ndarray  # (T + 2,) int32 offset of the material's tile in ``tiles_m1``
    t_tile_scale: np.ndarray  # (T + 2,) float32 tile texels per metre
    t_tile_strength: np.ndarray  # (T + 2,) float32 pattern contrast (0 on atlas-textured faces)
    t_tile_y_for_u: np.ndarray  # (T + 2,) bool tile column from world y (face normal ~x)
    t_tile_y_for_v: np.ndarray  # (T + 2,) bool tile row from world y (face normal ~z)
    t_flags: np.ndarray  # (T + 2,) int8 TEXTURED | EMITS
    t_emissive: np.ndarray  # (T + 2, 3) float32 emitted radiance (sky colour on row T)
    t_lamp_t: np.ndarray  # (L, T + 2) float32 0.9 · max(0, n · (lamp - plane point)) per lamp on
    t_face_tex: np.ndarray  # (T + 2,) int32 face whose atlas texture applies, -1 for none
    t_owner: np.ndarray  # (T + 2,) int32 index into world.elements, -1 for none
    t_label: np.ndarray  # (T + 2,) int8 LABEL_*
    special_any: bool  # any atlas-textured or emissive triangle (or a non-black sky)
    tiles_m1: np.ndarray  # (K * 256 * 256,) float32 material tiles minus 1, flattened
    lamp_pos: np.ndarray  # (L, 3) float64 positions of lamps that are on
    lamp_rgb: np.ndarray  # (L, 3) float32 light colour × intensity

    def cos_table(self, sd: np.ndarray) -> np.ndarray:
        """(T + 2,) float32 ``sd`` (per triangle) with 1 on the sky and back-face rows."""
        out = np.ones(len(sd) + 2, np.float32)
        out[: len(sd)] = sd
        return out


@dataclass(frozen=True, slots=True)
class _Look:
    """What every face of one solid shares besides its material.

    Attributes:
        emissive: Emitted radiance, linear RGB (0 for a surface that only reflects).
        owner: Index into ``world.elements`` of the element the solid belongs to, -1 for none.
        label: ``LABEL_*`` class of the solid's pixels.
    """

    emissive: RGB = (0.0, 0.0, 0.0)
    owner: int = -1
    label: int = LABEL_NONE


_PLAIN = _Look()


def _quad(center: np.ndarray, u: np.ndarray, v: np.ndarray, hu: float, hv: float) -> np.ndarray:
    """(6, 3) two triangles of the rectangle ``center ± u·hu ± v·hv``; corner 0 is top left."""
    tl = center - u * hu - v * hv
    tr = center + u * hu - v * hv
    br = center + u * hu + v * hv
    bl = center - u * hu + v * hv
    return np.stack([tl, bl, br, tl, br, tr])


def _texture_down(n: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """(3,) unit texture-row direction of a face with outward normal ``n``.

    World down projected onto the face, or a copy of ``fallback`` for faces within ~25° of
    horizontal.
    """
    if abs(n[2]) < 0.9:
        v: np.ndarray = -(_UP - n * n[2])
        v /= np.linalg.norm(v)
        return v
    return fallback.copy()


def _cap_fan(
    cap_c: np.ndarray,
    n: np.ndarray,
    lat: np.ndarray,
    ver: np.ndarray,
    radius: float,
    n_seg: int,
) -> np.ndarray:
    """(3·n_seg, 3) triangles of a disc fanned from its centre, wound to face along ``n``.

    The disc has centre ``cap_c`` and ``radius`` (metres) in the plane spanned by the unit
    vectors ``lat`` and ``ver``.
    """
    tris = []
    for k in range(n_seg):
        t0, t1 = 2 * np.pi * k / n_seg, 2 * np.pi * (k + 1) / n_seg
        p0 = cap_c + radius * (np.cos(t0) * lat + np.sin(t0) * ver)
        p1 = cap_c + radius * (np.cos(t1) * lat + np.sin(t1) * ver)
        tri = np.stack([cap_c, p0, p1])
        if np.cross(p0 - cap_c, p1 - cap_c) @ n < 0:
            tri = tri[[0, 2, 1]]
        tris.append(tri)
    return np.concatenate(tris)


class _Builder:
    """Collects face records (vertices, texture frame, material, look) and atlas textures."""

    def __init__(self) -> None:
        self.verts: list[np.ndarray] = []
        self.face_rows: list[tuple[Any, ...]] = []
        self.textures: list[np.ndarray] = []
        self.tex_ids: dict[int, int] = {}
        self.face_obj: list[int] = []  # closed convex solid (box, cylinder) of each face
        self.n_obj = 0

    def texture(self, img: np.ndarray) -> int:
        key = id(img)
        if key not in self.tex_ids:
            self.tex_ids[key] = len(self.textures)
            self.textures.append(img)
        return self.tex_ids[key]

    def face(
        self,
        center: np.ndarray,
        n: np.ndarray,
        u: np.ndarray,
        v: np.ndarray,
        hu: float,
        hv: float,
        mat: Material | RGB,
        *,
        tex: int = -1,
        look: _Look = _PLAIN,
    ) -> None:
        """Add the rectangle ``center ± u·hu ± v·hv`` with outward normal ``n``."""
        quad = _quad(center, u, v, hu, hv)
        self.verts.append(quad)
        self.face_obj.append(self.n_obj - 1)
        if isinstance(mat, Material):
            color, kind, strength, scale = (
                mat.color,
                mat.texture,
                mat.texture_strength,
                mat.texture_scale,
            )
        else:
            color, kind, strength, scale = mat, "plain", 0.0, 1.0
        self.face_rows.append(
            (
                quad[0],
                u,
                v,
                n,
                (2 * hu, 2 * hv),
                color,
                look.emissive,
                tex,
                MATERIAL_KINDS.index(kind),
                strength,
                TEXELS_PER_M[kind] * scale,
                look.owner,
                look.label,
            )
        )

    def box(
        self,
        center: Any,
        R: np.ndarray,
        size: Any,
        mat: Material | RGB,
        *,
        front_tex: int = -1,
        front_mat: Material | RGB | None = None,
        look: _Look = _PLAIN,
    ) -> None:
        """Add a box; its local +z face (R[:, 2]) is the 'front' that may carry a texture."""
        self.n_obj += 1
        c = np.asarray(center, np.float64)
        s = np.asarray(size, np.float64) / 2
        for i in range(3):
            for sign in (1.0, -1.0):
                n = sign * R[:, i]
                v = _texture_down(n, R[:, 0 if i != 0 else 1])
                u = np.cross(n, v)
                hu = float(abs(s @ (R.T @ u)))
                hv = float(abs(s @ (R.T @ v)))
                front = i == 2 and sign > 0
                self.face(
                    c + n * s[i],
                    n,
                    u,
                    v,
                    hu,
                    hv,
                    (front_mat if (front and front_mat is not None) else mat),
                    tex=front_tex if front else -1,
                    look=look,
                )

    def cylinder(
        self,
        base: Any,
        axis: Any,
        radius: float,
        height: float,
        mat: Material | RGB,
        *,
        cap_tex: int = -1,
        n_seg: int = 24,
        look: _Look = _PLAIN,
        knurl: bool = False,
    ) -> None:
        """Add a closed cylinder from ``base`` along unit ``axis``; the top cap may be textured."""
        self.n_obj += 1
        a = np.asarray(axis, np.float64)
        a /= np.linalg.norm(a)
        b = np.asarray(base, np.float64)
        lat, ver, _ = orthonormal_basis(a)
        top = b + a * height
        for k in range(n_seg):
            t0, t1 = 2 * np.pi * k / n_seg, 2 * np.pi * (k + 1) / n_seg
            tm = (t0 + t1) / 2
            nrm = np.cos(tm) * lat + np.sin(tm) * ver
            half_w = radius * np.sin(np.pi / n_seg)
            ctr = b + a * height / 2 + nrm * radius * np.cos(np.pi / n_seg)
            u = np.cross(nrm, -a)  # tangent; v = -axis
            col = mat
            if knurl and k % 2 and not isinstance(mat, Material):
                col = (mat[0] * 0.8, mat[1] * 0.8, mat[2] * 0.8)
            self.face(ctr, nrm, u, -a, half_w, height / 2, col, look=look)
        # caps as polygons fanned from the centre, each triangle a sliver of one textured face
        for cap_c, n, tex in ((top, a, cap_tex), (b, -a, -1)):
            v = _texture_down(n, lat)
            u = np.cross(n, v)
            # one face record covering the whole cap: add a dummy quad then replace its triangles
            self.face(cap_c, n, u, v, radius, radius, mat, tex=tex, look=look)
            self.verts[-1] = _cap_fan(cap_c, n, lat, ver, radius, n_seg)


def _assemble(b: _Builder, world: World) -> Scene:
    """The ray-casting scene and shading tables of the faces collected in ``b``."""
    o3d = _open3d()
    # triangles: each face record has a (k*3, 3) vertex block
    counts = np.array([len(v) // 3 for v in b.verts])
    V = np.concatenate(b.verts).astype(np.float32)
    T = np.arange(len(V), dtype=np.uint32).reshape(-1, 3)
    tri_face = np.repeat(np.arange(len(b.verts), dtype=np.int32), counts)
    rc = o3d.t.geometry.RaycastingScene()
    rc.add_triangles(o3d.core.Tensor(V), o3d.core.Tensor(T))
    cols = list(zip(*b.face_rows, strict=True))
    atlas, rects = pack_atlas(b.textures)
    tex_idx = np.array(cols[7], np.int32)
    tex_rect = np.zeros((len(tex_idx), 4), np.int32)
    has = tex_idx >= 0
    tex_rect[has] = rects[tex_idx[has]]
    F = len(tex_idx)
    edges, edge_face, edge_group = boundary_edges(b.verts)
    lamps_on = [lp for lp in world.lamps if lp.state]
    n_t = len(tri_face)
    tv = V.reshape(-1, 3, 3).astype(np.float64)
    tn = np.cross(tv[:, 1] - tv[:, 0], tv[:, 2] - tv[:, 0])
    tn /= np.maximum(np.linalg.norm(tn, axis=1, keepdims=True), 1e-30)
    face_n = np.array(cols[3], np.float64)
    face_axis = np.abs(face_n).argmax(axis=1)  # dominant axis of each face normal

    def per_tri(values: Any, dtype: Any, fill: Any = 0, sky: Any = None) -> np.ndarray:
        arr = np.asarray(values)[tri_face]
        out = np.empty((n_t + 2, *arr.shape[1:]), dtype)
        out[:n_t] = arr
        out[n_t:] = fill
        if sky is not None:
            out[n_t] = sky
        return out

    key = np.asarray(world.key_light, np.float64)
    key = key / np.linalg.norm(key)
    base = world.ambient * (0.8 + 0.2 * tn[:, 2]) + world.key_strength * np.maximum(tn @ key, 0.0)
    lamp_pos = np.array([lp.position for lp in lamps_on], np.float64).reshape(-1, 3)
    # n · (lamp - p) is the same for every point p of a triangle's plane
    lamp_c = np.einsum("ij,ilj->il", tn, lamp_pos[None, :, :] - tv[:, None, 0, :])
    t_lamp = np.zeros((n_t + 2, len(lamp_pos)), np.float32)
    t_lamp[:n_t] = 0.9 * np.maximum(lamp_c, 0.0)
    t_emissive = per_tri(np.array(cols[6], np.float32), np.float32, 0.0, world.sky_color)
    t_albedo = np.zeros((n_t + 2, 4), np.float32)
    t_albedo[:n_t, :3] = np.array(cols[5], np.float32)[tri_face]
    t_albedo[:n_t, 3] = base
    # tile coordinates: (x, z) for faces facing ~y, (y, z) facing ~x, (x, y) facing ~z
    t_face_tex = per_tri(np.where(has, np.arange(F), -1).astype(np.int32), np.int32, -1)
    emits = np.any(t_emissive > 0, axis=1)
    strength = per_tri(np.array(cols[9], np.float32), np.float32)
    strength[t_face_tex >= 0] = 0.0  # the atlas texture replaces the material pattern
    t_flags = np.where(t_face_tex >= 0, TEXTURED, 0) | np.where(emits, EMITS, 0)
    # atlas coordinates of a face point p: ((p - origin) · u / extent) scaled to the rect
    f_org = np.array(cols[0], np.float64)
    f_ext = np.maximum(np.array(cols[4], np.float64), 1e-6)
    tex_maps = []
    for k, axis_vec in enumerate((np.array(cols[1], np.float64), np.array(cols[2], np.float64))):
        a = axis_vec / f_ext[:, k : k + 1]
        m = np.zeros((F, 6), np.float64)
        m[:, :3] = a
        m[:, 3] = -np.einsum("ij,ij->i", a, f_org)
        m[:, 4] = tex_rect[:, 2 + k] - 1
        m[:, 5] = tex_rect[:, k]
        tex_maps.append(m.astype(np.float32))
    tiles = np.stack([material_tile(k) for k in MATERIAL_KINDS])
    return Scene(
        raycaster=rc,
        tri_face=tri_face,
        face_of_tri=np.append(tri_face, -1).astype(np.int32),
        tri_point=tv[:, 0].copy(),
        tri_normal=tn,
        origin=np.array(cols[0], np.float64),
        u=np.array(cols[1], np.float64),
        v=np.array(cols[2], np.float64),
        normal=np.array(cols[3], np.float32),
        extent=np.array(cols[4], np.float64),
        tex_rect=tex_rect,
        face_obj=np.array(b.face_obj, np.int32),
        atlas=atlas,
        edges=edges,
        edge_face=edge_face,
        edge_group=edge_group,
        t_albedo=t_albedo,
        t_albedo_t=np.ascontiguousarray(t_albedo[:, :3].T),
        t_base=np.ascontiguousarray(t_albedo[:, 3]),
        t_tile_off=per_tri(np.array(cols[8], np.int32) * (TILE * TILE), np.int32),
        t_tile_scale=per_tri(np.array(cols[10], np.float32), np.float32),
        t_tile_strength=strength,
        t_tile_y_for_u=per_tri(face_axis == 0, bool, False),
        t_tile_y_for_v=per_tri(face_axis == 2, bool, False),
        t_flags=t_flags.astype(np.int8),
        t_emissive=t_emissive,
        t_lamp_t=np.ascontiguousarray(t_lamp.T),
        t_face_tex=t_face_tex,
        t_owner=per_tri(np.array(cols[11], np.int32), np.int32, -1),
        t_label=per_tri(np.array(cols[12], np.int8), np.int8, LABEL_NONE),
        special_any=bool(np.any(t_flags != 0)),
        tex_col=tex_maps[0],
        tex_row=tex_maps[1],
        tiles_m1=(tiles - 1.0).astype(np.float32).ravel(),
        lamp_pos=lamp_pos,
        lamp_rgb=np.array(
            [np.asarray(lp.light_color) * lp.intensity for lp in lamps_on], np.float32
        ).reshape(-1, 3),
    )


def _open3d() -> Any:
    from spotlight._deps import require

    return require("open3d", extra="core")


def _scaled(color: RGB, f: float) -> RGB:
    return (float(color[0]) * f, float(color[1]) * f, float(color[2]) * f)


def _frame(normal: Any) -> np.ndarray:
    lat, ver, n = orthonormal_basis(normal)
    return np.stack([lat, ver, n], axis=1)


def _add_switch(b: _Builder, sw: SwitchElement, owner: int) -> None:
    R = _frame(sw.normal)
    lat, ver, n = R[:, 0], R[:, 1], R[:, 2]
    c = np.asarray(sw.center)
    holes = []
    for bt in sw.buttons:
        d = np.asarray(bt.center) - c
        holes.append((float(d @ lat), float(-(d @ ver)), bt.size[0], bt.size[1]))
    knob = any(bt.action == "turn" for bt in sw.buttons)
    lever = any(bt.action == "lever" for bt in sw.buttons)
    if lever:
        holes = [(x, y, w * 1.8, h * 1.3) for x, y, w, h in holes]
    look = _Look(owner=owner, label=LABEL_SWITCH)
    ptex = b.texture(_plate_tex(sw.plate_size, sw.plate_color, tuple(holes), round_holes=knob))
    side = _scaled(sw.plate_color, 0.85)
    b.box(
        c - n * sw.plate_depth / 2,
        R,
        (*sw.plate_size, sw.plate_depth),
        side,
        front_tex=ptex,
        front_mat=sw.plate_color,
        look=look,
    )
    bside = _scaled(sw.button_color, 0.8)
    for bt in sw.buttons:
        bc = np.asarray(bt.center)
        if bt.action == "turn":
            tex = b.texture(_knob_tex(bt.size[0], sw.button_color, state=bt.state))
            b.cylinder(
                bc - n * bt.protrusion,
                n,
                bt.size[0] / 2,
                bt.protrusion,
                bside,
                cap_tex=tex,
                look=look,
                knurl=True,
            )
        elif bt.action == "lever":
            boss = (bt.size[0] * 1.6, bt.size[1] * 1.1, 0.005)
            b.box(bc + n * 0.0025, R, boss, bside, look=look)
            tilt = np.deg2rad(25.0 if bt.state else -25.0)
            direction = rotation_about_axis(lat, -tilt) @ n  # +tilt lifts the tip upwards
            second = np.cross(direction, lat)
            RL = np.stack([lat, second, direction], 1)
            L = bt.protrusion
            b.box(
                bc + direction * L / 2,
                RL,
                (0.007, 0.007, L),
                sw.button_color,
                look=look,
            )
        else:
            tex = b.texture(
                _button_tex(
                    bt.size,
                    sw.button_color,
                    bt.symbol,
                    state=bt.state,
                    rocker=bt.action == "rocker",
                )
            )
            b.box(
                bc - n * bt.protrusion / 2,
                R,
                (*bt.size, bt.protrusion),
                bside,
                front_tex=tex,
                front_mat=sw.button_color,
                look=look,
            )


def _add_handle(b: _Builder, h: HandleElement, owner: int) -> None:
    ax = np.asarray(h.axis) / np.linalg.norm(h.axis)
    n = np.asarray(h.normal) / np.linalg.norm(h.normal)
    third = np.cross(n, ax)
    R = np.stack([ax, third, n], 1)
    c = np.asarray(h.center)
    t = 2 * h.bar_radius
    look = _Look(owner=owner, label=LABEL_HANDLE)
    b.box(c, R, (h.length, t, t), h.color, look=look)
    for s in (-1, 1):
        post = c + ax * s * (h.length / 2 - t) - n * (h.standoff / 2)
        b.box(post, R, (t * 0.8, t * 0.8, h.standoff), h.color, look=look)


def _add_door(b: _Builder, d: SwingDoor) -> None:
    c, size, R = d.leaf_box()
    along, nrm = R[:, 0], R[:, 1]
    R2 = np.stack([along, np.cross(nrm, along), nrm], 1)
    b.box(
        c,
        R2,
        (size[0], size[2], size[1]),
        Material(color=d.color, texture="wood", texture_strength=0.05),
    )


def _add_drawer(b: _Builder, d: Drawer) -> None:
    R = _frame(d.axis)
    ax = R[:, 2]
    fc = d.front_center()
    mat = Material(color=d.color, texture="wood", texture_strength=0.08)
    b.box(fc - ax * d.front_thickness / 2, R, (*d.front_size, d.front_thickness), mat)
    body_c = fc - ax * (d.front_thickness + d.body_depth / 2)
    b.box(
        body_c,
        R,
        (d.front_size[0] - 0.04, d.front_size[1] - 0.04, d.body_depth),
        Material(color=(0.8, 0.75, 0.68), texture="wood"),
    )


def _add_lamp(b: _Builder, lp: Lamp) -> None:
    p = np.asarray(lp.position)
    glow = _scaled(lp.light_color, 3.0 * lp.intensity) if lp.state else (0.0, 0.0, 0.0)
    shade = Material(color=lp.shade_color, texture="fabric", texture_strength=0.05)
    base = p - np.array([0, 0, lp.shade_height / 2])
    b.cylinder(
        base,
        (0, 0, 1),
        lp.shade_radius,
        lp.shade_height,
        shade,
        look=_Look(emissive=glow),
        n_seg=20,
    )
    R = np.eye(3)
    if lp.kind == "ceiling":
        b.box(
            p + np.array([0, 0, lp.shade_height / 2 + 0.3]),
            R,
            (0.012, 0.012, 0.6),
            (0.15, 0.15, 0.15),
        )
    else:
        b.box(base - np.array([0, 0, base[2] / 2]), R, (0.025, 0.025, base[2]), (0.2, 0.2, 0.22))
        b.cylinder((p[0], p[1], 0.0), (0, 0, 1), 0.14, 0.03, (0.2, 0.2, 0.22), n_seg=16)


def _add_decor(b: _Builder, dc: Decor, seed: int) -> None:
    R = _frame(dc.normal)
    n = R[:, 2]
    tex = b.texture(_decor_tex(dc.kind, dc.size, dc.color, seed))
    side = _scaled(dc.color, 0.8)
    b.box(
        np.asarray(dc.center) - n * dc.depth / 2,
        R,
        (*dc.size, dc.depth),
        side,
        front_tex=tex,
        front_mat=dc.color,
        look=_Look(label=LABEL_DISTRACTOR),
    )


def build_scene(world: World) -> Scene:
    """Triangulate ``world`` (cached on the world until its state or lighting changes)."""
    key = (
        "scene",
        world.state_key(),
        world.ambient,
        tuple(world.key_light),
        world.key_strength,
        tuple(world.sky_color),
        tuple((lp.position, lp.intensity, lp.light_color) for lp in world.lamps),
    )
    cached = world._cache.get("scene")
    if cached is not None and cached[0] == key:
        hit: Scene = cached[1]
        return hit
    b = _Builder()
    for box in world.boxes:
        c, s = np.cos(box.yaw), np.sin(box.yaw)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        # local z must be up for the "front" convention not to matter: plain boxes only
        b.box(box.center, R, box.size, box.material)
    for k, e in enumerate(world.elements):
        if isinstance(e, SwitchElement):
            _add_switch(b, e, k)
        else:
            _add_handle(b, e, k)
    for d in world.doors:
        _add_door(b, d)
    for dr in world.drawers:
        _add_drawer(b, dr)
    for lp in world.lamps:
        _add_lamp(b, lp)
    for i, dc in enumerate(world.decor):
        _add_decor(b, dc, world.seed * 100 + i)
    scene = _assemble(b, world)
    world._cache["scene"] = (key, scene)
    return scene
