tools:
  - {tool_id: a, source: orbit, tag_size: .inf}
