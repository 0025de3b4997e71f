"""Builders that turn a parsed flowscene scene into Blender data (needs bpy)."""
