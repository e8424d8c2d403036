tools:
  - {tool_id: a, source: orbit, fps: .inf}
