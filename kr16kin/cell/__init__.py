"""The robot in its cell: obstacles (scene, cell files), collision checks against the scene and
the arm itself (real meshes, clearance), the self-collision pairs that can be skipped, the broad phase."""
