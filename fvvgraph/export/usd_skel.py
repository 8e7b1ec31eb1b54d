"""UsdSkel export of clips: skeleton, animation, rigid capsule proxy, optional display curves.

A clip becomes this stage (``defaultPrim`` ``Character``)::

    /Character             SkelRoot
      Skeleton             Skeleton: joints (parent-before-child paths), bindTransforms and
                           restTransforms (pure translations: rest joint frames are world-aligned),
                           skel:animationSource → Anim
      Anim                 SkelAnimation: joints, and at every frame translations (float3, exact
                           local translations), rotations (quatf, solved from bone directions),
                           scales (half3, all 1) — equal sample counts; custom
                           ``fvvgraph:sourceFrame`` (int, the clip frame of each time code) and
                           ``fvvgraph:sourceClip`` (string)
      Proxy                Mesh: capsules per bone at rest, rigidly bound (SkelBindingAPI,
                           jointIndices/jointWeights with elementSize 1, weight 1)
      Display/Joints       Points (optional): joint positions per frame, skeleton space
      Display/Bones        BasisCurves (optional): one linear 2-point curve per bone

Stage metadata: ``upAxis = "Y"``, ``metersPerUnit = 1``, ``timeCodesPerSecond =
framesPerSecond = fps``, time codes ``0 … F-1`` (time code = clip frame), ``customLayerData``
``{format: "fvvgraph.usd", version: 1, kind: "clip", clip, layout (JSON), joint_order (JSON)}``.
How missing joints are authored: see :mod:`fvvgraph.export.rig` (rest local transform held).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.errors import InputError, input_error
from fvvgraph.export._usd_common import gf_quats, pxr, stage_metadata, staged_output
from fvvgraph.export.proxy import ProxyMesh, proxy_mesh
from fvvgraph.export.rig import Pose, Rig, make_rig, solve_pose

__all__ = ["ANIM", "ROOT", "SKELETON", "author_animation", "author_character", "author_display",
           "read_usd_joints", "write_clip_usd"]

#: Prim paths of the character in every fvvgraph USD layer.
ROOT = "/Character"
SKELETON = f"{ROOT}/Skeleton"
ANIM = f"{ROOT}/Anim"


def _translation_matrices(t: np.ndarray) -> Any:
    from pxr import Vt

    m = np.broadcast_to(np.eye(4), (t.shape[0], 4, 4)).copy()
    m[:, 3, :3] = t  # Gf matrices are row-vector: the translation is the last row
    return Vt.Matrix4dArray.FromNumpy(m)


def author_character(stage: Any, rig: Rig, *, proxy: ProxyMesh | None = None,
                     root: str = ROOT) -> None:
    """Define the SkelRoot, Skeleton, (empty) SkelAnimation and proxy mesh of ``rig``.

    The animation's samples are authored by :func:`author_animation` (or come from value clips).
    """
    from pxr import Sdf, UsdGeom, UsdSkel, Vt

    UsdSkel.Root.Define(stage, root)
    skel = UsdSkel.Skeleton.Define(stage, f"{root}/Skeleton")
    joints = Vt.TokenArray(list(rig.joint_paths))
    skel.CreateJointsAttr(joints)
    skel.CreateBindTransformsAttr(_translation_matrices(rig.rest_positions))
    skel.CreateRestTransformsAttr(_translation_matrices(rig.rest_offsets))
    skel.CreateJointNamesAttr(Vt.TokenArray(list(rig.joint_names)))
    anim = UsdSkel.Animation.Define(stage, f"{root}/Anim")
    anim.CreateJointsAttr(joints)
    UsdSkel.BindingAPI.Apply(skel.GetPrim()).CreateAnimationSourceRel().SetTargets(
        [Sdf.Path(f"{root}/Anim")])
    if proxy is None:
        return
    mesh = UsdGeom.Mesh.Define(stage, f"{root}/Proxy")
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(proxy.vertices.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([3] * len(proxy.faces)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(proxy.faces.reshape(-1).astype(np.int32)))
    mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(proxy.normals.astype(np.float32)))
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    lo, hi = proxy.vertices.min(axis=0), proxy.vertices.max(axis=0)
    mesh.CreateExtentAttr(Vt.Vec3fArray.FromNumpy(np.stack([lo, hi]).astype(np.float32)))
    binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    binding.CreateSkeletonRel().SetTargets([Sdf.Path(f"{root}/Skeleton")])
    binding.CreateJointIndicesPrimvar(False, 1).Set(
        Vt.IntArray.FromNumpy(proxy.joints.astype(np.int32)))
    binding.CreateJointWeightsPrimvar(False, 1).Set(
        Vt.FloatArray.FromNumpy(np.ones(len(proxy.joints), dtype=np.float32)))
    from pxr import Gf

    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))


def author_animation(stage: Any, pose: Pose, *, time_offset: int = 0, anim: str = ANIM,
                     source_clip: str | None = None, source_frames: np.ndarray | None = None,
                     ) -> None:
    """Author ``pose`` on the SkelAnimation at ``anim``, one sample per frame.

    Frame ``f`` goes to time code ``time_offset + f``. ``fvvgraph:sourceFrame`` gets
    ``source_frames[f]`` (default ``f``); ``fvvgraph:sourceClip`` the clip's name.
    """
    from pxr import Sdf, UsdSkel, Vt

    a = UsdSkel.Animation(stage.GetPrimAtPath(anim))
    t_attr = a.CreateTranslationsAttr()
    r_attr = a.CreateRotationsAttr()
    s_attr = a.CreateScalesAttr()
    prim = a.GetPrim()
    f_attr = prim.CreateAttribute("fvvgraph:sourceFrame", Sdf.ValueTypeNames.Int, custom=True)
    if source_clip is not None:
        prim.CreateAttribute("fvvgraph:sourceClip", Sdf.ValueTypeNames.String,
                             custom=True).Set(source_clip, float(time_offset))
    frames = np.arange(pose.n_frames) if source_frames is None else np.asarray(source_frames)
    ones = Vt.Vec3hArray.FromNumpy(np.ones((pose.rotations.shape[1], 3), dtype=np.float16))
    translations = pose.translations.astype(np.float32)
    for f in range(pose.n_frames):
        time = float(time_offset + f)
        t_attr.Set(Vt.Vec3fArray.FromNumpy(translations[f]), time)
        r_attr.Set(gf_quats(pose.rotations[f]), time)
        s_attr.Set(ones, time)
        f_attr.Set(int(frames[f]), time)


def author_display(stage: Any, rig: Rig, positions: np.ndarray, *, root: str = ROOT,
                   time_offset: int = 0) -> None:
    """Display-only Points (joints) and BasisCurves (bones) at ``positions``.

    ``positions : (F, J, 3) float, metres``, export order; an empty F defines the prims only.
    """
    from pxr import UsdGeom, Vt

    points = UsdGeom.Points.Define(stage, f"{root}/Display/Joints")
    bones = np.array(rig.bones(), dtype=np.int64).reshape(-1, 2)
    curves = UsdGeom.BasisCurves.Define(stage, f"{root}/Display/Bones")
    curves.CreateTypeAttr(UsdGeom.Tokens.linear)
    curves.CreateCurveVertexCountsAttr(Vt.IntArray([2] * len(bones)))
    curves.CreateWidthsAttr(Vt.FloatArray([0.01]))
    curves.SetWidthsInterpolation(UsdGeom.Tokens.constant)
    points.CreateWidthsAttr(Vt.FloatArray([0.03]))
    points.SetWidthsInterpolation(UsdGeom.Tokens.constant)
    p_attr, c_attr = points.CreatePointsAttr(), curves.CreatePointsAttr()
    pe_attr, ce_attr = points.CreateExtentAttr(), curves.CreateExtentAttr()
    pos = positions.astype(np.float32)
    for f in range(pos.shape[0]):
        time = float(time_offset + f)
        seg = pos[f][bones.reshape(-1)] if len(bones) else np.zeros((0, 3), np.float32)
        lo, hi = pos[f].min(axis=0), pos[f].max(axis=0)
        p_attr.Set(Vt.Vec3fArray.FromNumpy(pos[f]), time)
        c_attr.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(seg)), time)
        ext = Vt.Vec3fArray.FromNumpy(np.stack([lo - 0.015, hi + 0.015]))
        pe_attr.Set(ext, time)
        ce_attr.Set(ext, time)


def _clip_stage(clip: Clip, rig: Rig, *, proxy: bool, display: bool) -> Any:
    from pxr import Usd

    pose = solve_pose(rig, clip.positions)
    stage = Usd.Stage.CreateInMemory()
    author_character(stage, rig, proxy=proxy_mesh(rig) if proxy else None)
    author_animation(stage, pose, source_clip=clip.name)
    if display:
        author_display(stage, rig, pose.positions)
    stage_metadata(stage, fps=clip.fps, n_frames=clip.n_frames, default_prim=ROOT[1:], kind="clip",
                   extra={"clip": clip.name, "layout": clip.layout.to_dict(),
                          "joint_order": rig.order.tolist()})
    return stage


def write_clip_usd(path: str | os.PathLike[str], clip: Clip, *, rig: Rig | None = None,
                   proxy: bool = True, display: bool = False) -> Path:
    """Write ``clip`` as a UsdSkel stage (``.usda``, ``.usdc`` or ``.usd``), atomically.

    Parameters
    ----------
    path : path-like
        Output file; an unwritable location raises :class:`InputError` and writes nothing.
    clip : Clip
    rig : Rig, optional
        Defaults to :func:`~fvvgraph.export.rig.make_rig` of the clip.
    proxy : bool
        Add the rigidly bound capsule mesh.
    display : bool
        Add display Points and BasisCurves.
    """
    pxr()
    target = Path(path)
    if target.suffix not in (".usda", ".usdc", ".usd"):
        raise input_error(target, f"expected a .usda, .usdc or .usd file, got {target.suffix!r}")
    rig = rig or make_rig(clip)
    stage = _clip_stage(clip, rig, proxy=proxy, display=display)
    with staged_output(target, folder=False) as tmp:
        if not stage.GetRootLayer().Export(str(tmp)):
            raise input_error(target, "usd-core could not write the layer")
    return target


def read_usd_joints(stage: Any, *, root: str = ROOT) -> tuple[np.ndarray, tuple[str, ...]]:
    """World joint positions at every time code of a stage's skeleton, as UsdSkel computes them.

    Parameters
    ----------
    stage : Usd.Stage or path-like
    root : str
        Path of the SkelRoot.

    Returns
    -------
    positions : (T, J, 3) float64, metres
        At time codes ``start … end``, in the skeleton's joint order, world space (any transform
        above the skeleton included).
    joints : tuple of str
        The skeleton's joint paths.
    """
    from pxr import Usd, UsdGeom, UsdSkel

    if not isinstance(stage, Usd.Stage):
        stage = Usd.Stage.Open(str(stage))
    prim = stage.GetPrimAtPath(root)
    if not prim or not prim.IsA(UsdSkel.Root):
        raise InputError(f"{stage.GetRootLayer().identifier}: no SkelRoot at {root}")
    cache = UsdSkel.Cache()
    skel_root = UsdSkel.Root(prim)
    cache.Populate(skel_root, Usd.PrimDefaultPredicate)
    skel = UsdSkel.Skeleton(stage.GetPrimAtPath(f"{root}/Skeleton"))
    query = cache.GetSkelQuery(skel)
    start, end = int(stage.GetStartTimeCode()), int(stage.GetEndTimeCode())
    out = []
    xformable = UsdGeom.Xformable(skel.GetPrim())
    for time in range(start, end + 1):
        xforms = np.array(query.ComputeJointSkelTransforms(Usd.TimeCode(time)))
        to_world = np.array(xformable.ComputeLocalToWorldTransform(Usd.TimeCode(time)))
        p = xforms[:, 3, :3]
        out.append(p @ to_world[:3, :3] + to_world[3, :3])
    return np.array(out), tuple(str(j) for j in skel.GetJointsAttr().Get())
