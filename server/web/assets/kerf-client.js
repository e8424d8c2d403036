// The browser side of Kerf's WebSocket protocol (docs/protocol.md, "Web
// view"): connects to /ws on the page's own origin (the access token travels
// as the cookie the page URL's ?token= set), acknowledges every message so
// the server sends only what this browser keeps up with, decodes the binary
// mesh and frame messages, and reconnects after a drop. window.kerf.stats
// records what arrived, for people (the status page) and for the tests.
'use strict';

const STATE_NAMES = ['idle', 'ok', 'lost', 'relocalizing', 'mapping'];
const REQUEST_KINDS = { relocalize: 1, start_mapping: 2, finish_mapping: 3, list_beams: 4, get_mesh: 5 };

function nowMs() { return performance.timeOrigin + performance.now(); }

class KerfConnection {
  constructor() {
    this.handlers = {};  // type -> [fn]
    this.received = 0;
    this.nextRequestId = 1;
    this.pending = new Map();  // request_id -> {resolve, timer}
    this.hello = null;
    this.connected = false;
    this.retryMs = 500;
    this.frameTools = [];
    this.stats = { messages: 0, poses: {}, poseLog: [], latenciesMs: [], frames: {}, frameLog: [],
                   meshes: {}, replies: [], errors: [], status: null, statusAt: 0, connects: 0 };
  }

  on(type, fn) { (this.handlers[type] = this.handlers[type] || []).push(fn); }
  emit(type, msg, extra) { for (const fn of this.handlers[type] || []) fn(msg, extra); }

  connect() {
    const scheme = location.protocol === 'https:' ? 'wss:' : 'ws:';
    const ws = new WebSocket(scheme + '//' + location.host + '/ws');
    ws.binaryType = 'arraybuffer';
    this.ws = ws;
    ws.onopen = () => {
      this.connected = true;
      this.received = 0;
      this.retryMs = 500;
      this.stats.connects++;
      if (this.frameTools.length) this.send({ type: 'subscribe', frames: this.frameTools });
      this.emit('link', true);
    };
    ws.onmessage = (ev) => this.onMessage(ev.data);
    ws.onclose = () => {
      this.connected = false;
      this.emit('link', false);
      for (const [id, p] of this.pending) { clearTimeout(p.timer); p.reject(new Error('connection closed')); }
      this.pending.clear();
      setTimeout(() => this.connect(), this.retryMs);
      this.retryMs = Math.min(this.retryMs * 2, 5000);
    };
  }

  send(obj) {
    if (this.ws && this.ws.readyState === WebSocket.OPEN) this.ws.send(JSON.stringify(obj));
  }

  onMessage(data) {
    const t = nowMs();
    this.received++;
    this.stats.messages++;
    let msg, payload = null;
    if (typeof data === 'string') {
      msg = JSON.parse(data);
    } else {
      const view = new DataView(data);
      const headerLen = view.getUint32(0, true);
      msg = JSON.parse(new TextDecoder().decode(new Uint8Array(data, 4, headerLen)));
      const offset = Math.ceil((4 + headerLen) / 4) * 4;
      payload = { buffer: data, offset };
    }
    try {
      this.dispatch(msg, payload, t);
    } finally {
      // Acknowledge after handling: the server's window follows this page's pace.
      this.send({ type: 'ack', count: this.received });
    }
  }

  dispatch(msg, payload, t) {
    const s = this.stats;
    switch (msg.type) {
      case 'hello':
        this.hello = msg;
        break;
      case 'pose': {
        s.poses[msg.tool_id] = (s.poses[msg.tool_id] || 0) + 1;
        const latency = t - msg.publish_time * 1000;
        s.latenciesMs.push(latency);
        if (s.latenciesMs.length > 20000) s.latenciesMs.splice(0, 10000);
        s.poseLog.push({ tool_id: msg.tool_id, frame_seq: msg.frame_seq, state: msg.state,
                         position: msg.position, orientation: msg.orientation,
                         beam_id: msg.beam_id, map_version: msg.map_version,
                         publish_time: msg.publish_time, received: t / 1000 });
        if (s.poseLog.length > 4000) s.poseLog.splice(0, 2000);
        break;
      }
      case 'mesh': {
        const v = new Float32Array(payload.buffer, payload.offset, msg.num_vertices * 3);
        const tri = new Uint32Array(payload.buffer, payload.offset + msg.num_vertices * 12, msg.num_triangles * 3);
        msg.vertices = v;
        msg.triangles = tri;
        // Sums in the order the DDS reference adds them (tests compare exactly).
        const sum = [0, 0, 0];
        for (let i = 0; i < v.length; i++) sum[i % 3] += v[i];
        let indexSum = 0;
        for (let i = 0; i < tri.length; i++) indexSum += tri[i];
        s.meshes[msg.beam_id] = { map_version: msg.map_version, num_vertices: msg.num_vertices,
                                  num_triangles: msg.num_triangles, num_tags: msg.tags.length,
                                  vertex_sum: sum, index_sum: indexSum, received: t / 1000 };
        break;
      }
      case 'frame': {
        msg.jpeg = new Blob([new Uint8Array(payload.buffer, payload.offset)], { type: 'image/jpeg' });
        s.frames[msg.tool_id] = (s.frames[msg.tool_id] || 0) + 1;
        s.frameLog.push({ tool_id: msg.tool_id, frame_seq: msg.frame_seq, width: msg.width,
                          height: msg.height, bytes: msg.jpeg.size, received: t / 1000,
                          exposure_time: msg.exposure_time });
        if (s.frameLog.length > 2000) s.frameLog.splice(0, 1000);
        break;
      }
      case 'status':
        s.status = msg;
        s.statusAt = t;
        break;
      case 'reply': {
        s.replies.push(msg);
        const p = this.pending.get(msg.request_id);
        if (p) { clearTimeout(p.timer); this.pending.delete(msg.request_id); p.resolve(msg); }
        break;
      }
      case 'error':
        s.errors.push(msg.message);
        break;
    }
    this.emit(msg.type, msg, t);
  }

  // Resolves with the reply (codes as on DDS: 0 ok, 1 malformed, ...).
  request(kind, fields = {}, timeoutMs = 60000) {
    const request_id = this.nextRequestId++;
    this.send(Object.assign({ type: 'request', request_id, kind }, fields));
    return new Promise((resolve, reject) => {
      const timer = setTimeout(() => { this.pending.delete(request_id); reject(new Error('no reply')); }, timeoutMs);
      this.pending.set(request_id, { resolve, reject, timer });
    });
  }

  subscribeFrames(tools) {
    this.frameTools = tools;
    this.send({ type: 'subscribe', frames: tools });
  }
}

function quantile(values, q) {
  if (!values.length) return NaN;
  const s = Float64Array.from(values).sort();
  return s[Math.min(s.length - 1, Math.floor(q * s.length))];
}

window.kerf = window.kerf || {};
window.kerf.STATE_NAMES = STATE_NAMES;
window.kerf.REQUEST_KINDS = REQUEST_KINDS;
window.kerf.quantile = quantile;
window.kerf.KerfConnection = KerfConnection;
