tools:
  - {tool_id: a, source: orbit, markers: [1, -2]}
