// The status page: every tool's source, camera and tracking state, rates and
// latencies, the beams with their versions, and buttons for the requests (the
// replies carry the same codes as over DDS).
'use strict';

const CAMERA_STATES = ['ok', 'opening', 'fault', 'ended'];

class StatusPage {
  constructor(conn) {
    this.conn = conn;
    conn.on('status', (s) => this.status(s));
    conn.on('beams', (b) => this.beams(b.beams));
    conn.on('reply', (r) => this.reply(r));
    document.getElementById('btn-list-beams').onclick = () => this.request('list_beams', {});
    setInterval(() => this.liveliness(), 500);
  }

  request(kind, fields) {
    return this.conn.request(kind, fields).catch((e) => this.note('request ' + kind + ': ' + e.message, false));
  }

  cell(tr, text, cls) {
    const td = document.createElement('td');
    td.textContent = text;
    if (cls) td.className = cls;
    tr.appendChild(td);
    return td;
  }

  button(td, label, id, fn) {
    const b = document.createElement('button');
    b.textContent = label;
    b.id = id;
    b.onclick = fn;
    td.appendChild(b);
  }

  // Rows are made once per tool and updated in place: a button being
  // pressed is never replaced under the finger.
  row(t) {
    const id = 'tool-' + t.tool_id;
    let tr = document.getElementById(id);
    if (tr) return tr;
    tr = document.createElement('tr');
    tr.id = id;
    for (let i = 0; i < 11; i++) this.cell(tr, '', i === 1 ? 'src' : '');
    const act = this.cell(tr, '', 'actions');
    const beam = () => document.getElementById('beam-input').value.trim() || 'auto';
    this.button(act, 'Relocalize', 'relocalize-' + t.tool_id,
                () => this.request('relocalize', { tool_id: t.tool_id, beam_id: beam() }));
    this.button(act, 'Start mapping', 'start-mapping-' + t.tool_id,
                () => this.request('start_mapping', { tool_id: t.tool_id, beam_id: beam() }));
    this.button(act, 'Finish mapping', 'finish-mapping-' + t.tool_id,
                () => this.request('finish_mapping', { tool_id: t.tool_id }));
    document.querySelector('#tools-table tbody').appendChild(tr);
    return tr;
  }

  set(td, text, cls) {
    if (td.textContent !== String(text)) td.textContent = text;
    if (cls !== undefined && td.className !== cls) td.className = cls;
  }

  status(s) {
    for (const t of s.tools) {
      const c = this.row(t).children;
      const state = window.kerf.STATE_NAMES[t.state] || t.state_name;
      this.set(c[0], t.tool_id);
      this.set(c[1], t.camera);
      this.set(c[2], (CAMERA_STATES[t.camera_state] || t.camera_state) + (t.camera_message ? ': ' + t.camera_message : ''),
               t.camera_state === 0 ? 'state-ok' : 'state-lost');
      this.set(c[3], state.toUpperCase(), 'state-' + state);
      this.set(c[4], t.beam_id ? t.beam_id + ' v' + t.map_version : '-');
      this.set(c[5], t.fps.toFixed(1));
      this.set(c[6], t.latency_p50_ms.toFixed(1) + ' / ' + t.latency_p99_ms.toFixed(1));
      this.set(c[7], t.frames_captured);
      this.set(c[8], t.frames_published);
      this.set(c[9], t.frames_dropped);
      this.set(c[10], t.camera_reopens);
    }
    this.liveliness();
  }

  liveliness() {
    const s = this.conn.stats.status;
    const el = document.getElementById('server-line');
    if (!s) { el.textContent = 'no status yet'; el.className = 'big state-lost'; return; }
    const age = (performance.timeOrigin + performance.now() - this.conn.stats.statusAt) / 1000;
    const alive = this.conn.connected && age < 3;
    el.textContent = s.server_id + ' ' + (alive ? 'alive' : 'silent for ' + age.toFixed(0) + ' s') +
      ' - ' + s.num_beams + ' beams' + (s.mapping_busy ? ', finishing a map' : '') +
      ', ' + s.web.clients + ' screens';
    el.className = 'big ' + (alive ? 'state-ok' : 'state-lost');
  }

  beams(list) {
    const key = JSON.stringify(list.map((b) => [b.beam_id, b.map_version, b.num_vertices]));
    if (key === this.beamsKey) return;
    this.beamsKey = key;
    const body = document.querySelector('#beams-table tbody');
    body.textContent = '';
    for (const b of list) {
      const tr = document.createElement('tr');
      this.cell(tr, b.beam_id);
      this.cell(tr, b.map_version);
      this.cell(tr, b.family);
      this.cell(tr, b.num_markers);
      this.cell(tr, b.num_vertices);
      this.cell(tr, b.num_triangles);
      const act = this.cell(tr, '');
      this.button(act, 'Use', 'use-' + b.beam_id, () => { document.getElementById('beam-input').value = b.beam_id; });
      this.button(act, 'Get mesh', 'get-mesh-' + b.beam_id, () => this.request('get_mesh', { beam_id: b.beam_id }));
      body.appendChild(tr);
    }
  }

  note(text, ok) {
    const li = document.createElement('li');
    li.textContent = text;
    li.className = ok ? 'code-ok' : 'code-err';
    const list = document.getElementById('replies');
    list.prepend(li);
    while (list.children.length > 50) list.lastChild.remove();
  }

  reply(r) {
    this.note('#' + r.request_id + ' ' + r.kind_name + ': ' + r.code_name.toUpperCase() + ' (' + r.code + ')' +
              (r.message ? ' - ' + r.message : '') + (r.map_version ? ' [v' + r.map_version + ']' : ''), r.code === 0);
    if (r.kind_name === 'list_beams' && r.code === 0) this.beams(r.beams);
  }
}

window.kerf.StatusPage = StatusPage;
