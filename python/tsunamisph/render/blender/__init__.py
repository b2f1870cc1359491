"""Scripts run inside Blender's own Python (bpy); never imported by the main package."""
