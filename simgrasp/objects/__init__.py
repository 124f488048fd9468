"""The rigid object: mesh, mass properties, friction, gravity, SDF; the shipped object set.

- model: ObjectModel, load_mesh, make_object (mass from density x volume, COM and inertia of the closed mesh)
- sdf: SDFGrid, build_sdf, cached_sdf, read_sdfgen (phi < 0 inside)
- shipped: shipped_objects, load_shipped, shipped_config (models/objects)
- sdf_kernel: phi_at (the same interpolant, compiled, for the numba stages)
- cache: mesh_key, cached (on-disk caches keyed by mesh content)
- procedural: generate_objects (seeded household-sized test solids in eight shape families, for bench_transfer)

May import: simgrasp.errors, simgrasp.config, simgrasp.fileio.
"""
