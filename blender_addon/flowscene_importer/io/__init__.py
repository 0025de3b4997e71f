"""Pure-Python reading of flowscene's exported scenes (no bpy): testable anywhere."""
