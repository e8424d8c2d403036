tools:
  - {tool_id: a, source: orb it,[1, -2]}
