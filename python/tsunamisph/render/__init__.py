"""The ``render`` stage: pictures, surface meshes, photorealistic frames and videos of a run.

Modules, one job each:

- :mod:`.runfolder` reads a run folder (``particles.pvd`` + ``snapshots/*.vtu``, ``case.toml``).
- :mod:`.scene` loads the static geometry (terrain and building STL, or wall particles).
- :mod:`.cameras` and :mod:`.quality` hold the typed camera and quality-preset configuration.
- :mod:`.contour` draws pressure-contour pictures offscreen (pyvista/VTK).
- :mod:`.surface` reconstructs the free surface (pysplashsurf) and writes STL/PLY meshes.
- :mod:`.merged` writes the merged water + terrain + buildings scene (glTF binary).
- :mod:`.photoreal` drives Blender Cycles in its own interpreter (:mod:`.blender_env`).
- :mod:`.video` encodes MP4 videos (imageio-ffmpeg); :mod:`.drape` drapes hazard maps.
- :mod:`.pipeline` plans and runs the whole stage; :mod:`.cli` is ``tsunamisph render``.
"""
