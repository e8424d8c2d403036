server_id: kerfd
log_level: info
dds: {domain: 5, config: dds.xml}
store: store
tools:
  - {tool_id: drill, source: 'orbit:0.4', fps: 30}
