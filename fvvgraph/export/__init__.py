"""Exports for DCCs, USD pipelines and game engines (USD through usd-core).

=========================  =====================================================================
:mod:`.rig`                parent-before-child joint order, rest pose, rotations from bone
                           directions and exact translations (shared by USD and glTF)
:mod:`.proxy`              capsule meshes per bone, rigidly bound
:mod:`.usd_skel`           UsdSkel stage of one clip
:mod:`.usd_library`        the graph library: clip layers, value-clip walks, graph prims, variants
:mod:`.usd_walks`          walk sequencing with value clips, baked blends, flattening
:mod:`.usd_meshes`         FVV mesh sequences (per-frame OBJ/PLY, changing topology)
:mod:`.gltf`               GLB: skeleton, skinned proxy, one animation per clip, graph in extras
:mod:`.godot`              Godot 4 AnimationNodeStateMachine ``.tres``
:mod:`.files`              from graph.json / walk.json files (what ``fvvgraph export`` runs)
=========================  =====================================================================

Names are imported lazily: ``import fvvgraph.export`` imports neither pxr nor trimesh.
"""

from __future__ import annotations

from fvvgraph._lazy import lazy_exports

_LAZY = {
    "Pose": "rig", "Rig": "rig", "forward_kinematics": "rig", "make_rig": "rig",
    "solve_pose": "rig",
    "ProxyMesh": "proxy", "proxy_mesh": "proxy",
    "read_usd_joints": "usd_skel", "write_clip_usd": "usd_skel",
    "UsdLibrary": "usd_library", "write_usd_library": "usd_library",
    "validate_stage": "_usd_common",
    "write_glb": "gltf",
    "godot_state_machine": "godot", "write_godot_state_machine": "godot",
    "EXPORT_KINDS": "files", "export_files": "files", "walk_clip": "files",
}

__all__ = sorted(_LAZY)


__getattr__, __dir__ = lazy_exports(__name__, _LAZY)
