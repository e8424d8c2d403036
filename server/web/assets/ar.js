// The AR view of one tool: its camera's live frame with the beam's contours
// (drawn by kerfd at the tracked pose) and large numbers beside it: tracking
// state, tags used, frame rate, latency and, once guidance runs, the distance
// and angle to the planned hole or cut.
'use strict';

class ArView {
  constructor(conn) {
    this.conn = conn;
    this.canvas = document.getElementById('ar-canvas');
    this.ctx = this.canvas.getContext('2d');
    this.tool = null;
    this.drawn = 0;
    this.times = [];
    this.decoding = false;
    this.next = null;
    conn.on('frame', (f) => { if (f.tool_id === this.tool) this.show(f); });
    conn.on('pose', (p) => { if (p.tool_id === this.tool) this.pose(p); });
    conn.on('guidance', (g) => { if (g.tool_id === this.tool) this.guidance(g); });
  }

  open(tool) {
    this.tool = tool;
    this.drawn = 0;
    this.times = [];
    document.getElementById('ar-empty').hidden = false;
    this.conn.subscribeFrames(tool ? [tool] : []);
  }

  close() { this.tool = null; this.conn.subscribeFrames([]); }

  // Decode off the message handler; a frame arriving meanwhile replaces the
  // one waiting (the server sends the next only after our ack anyway).
  show(f) {
    this.next = f;
    if (this.decoding) return;
    this.decoding = true;
    const f2 = this.next;
    this.next = null;
    createImageBitmap(f2.jpeg).then((bmp) => {
      if (this.canvas.width !== bmp.width || this.canvas.height !== bmp.height) {
        this.canvas.width = bmp.width;
        this.canvas.height = bmp.height;
      }
      this.ctx.drawImage(bmp, 0, 0);
      bmp.close && bmp.close();
      this.drawn++;
      this.lastFrame = { frame_seq: f2.frame_seq, width: f2.width, height: f2.height, state: f2.state };
      document.getElementById('ar-empty').hidden = true;
      const t = performance.now();
      this.times.push(t);
      while (this.times.length && t - this.times[0] > 2000) this.times.shift();
      if (this.times.length > 1) {
        const fps = (this.times.length - 1) / ((t - this.times[0]) / 1000);
        document.getElementById('ar-fps').textContent = fps.toFixed(1);
      }
    }).catch(() => {}).finally(() => {
      this.decoding = false;
      if (this.next) this.show(this.next);
    });
  }

  pose(p) {
    const name = window.kerf.STATE_NAMES[p.state] || p.state_name;
    const el = document.getElementById('ar-state');
    el.textContent = this.tool + ' ' + name.toUpperCase();
    el.className = 'big state-' + name;
    document.getElementById('ar-tags').textContent = p.markers_used;
    const lat = window.kerf.quantile(this.conn.stats.latenciesMs.slice(-60), 0.5);
    const st = this.conn.stats.status && this.conn.stats.status.tools.find((t) => t.tool_id === this.tool);
    document.getElementById('ar-latency').textContent =
      (st ? st.latency_p50_ms.toFixed(0) + ' + ' : '') + lat.toFixed(0) + ' ms';
  }

  // Guidance numbers (kerf/guidance, issue #15) as they arrive: each field
  // {label, value, unit, tolerance}; coloured by how far from the target.
  guidance(g) {
    const box = document.getElementById('guidance');
    box.hidden = false;
    box.textContent = '';
    for (const f of g.fields || []) {
      const row = document.createElement('div');
      row.className = 'row';
      const k = document.createElement('span');
      k.className = 'k';
      k.textContent = f.label;
      const v = document.createElement('span');
      const a = Math.abs(f.value);
      v.className = 'num ' + (f.tolerance === undefined ? '' : a <= f.tolerance ? 'good' : a <= 3 * f.tolerance ? 'near' : 'far');
      v.textContent = (f.value === null ? '-' : f.value.toFixed(1)) + ' ' + (f.unit || '');
      row.append(k, v);
      box.appendChild(row);
    }
  }
}

window.kerf.ArView = ArView;
