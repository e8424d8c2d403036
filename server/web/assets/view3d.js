// The 3D view: the beam's mesh and tags, every tool as its camera frustum at
// its pose (colour = tracking state), orbit/zoom with the mouse or a finger,
// and the mesh replaced when a new map version arrives. Beam frame: metres,
// +z up. Guidance (planned holes/cuts coloured by state, the bit or blade)
// is drawn into `operations` when the server sends it.
'use strict';

const STATE_COLORS = { 0: 0x9aa0a6, 1: 0x35c4ff, 2: 0xff5252, 3: 0xffb020, 4: 0xd070ff };
const BEAM_COLOR = 0xd9a066;
const BACKGROUND = 0x16181b;

class View3d {
  constructor(canvas, labels, conn) {
    this.canvas = canvas;
    this.labels = labels;
    this.conn = conn;
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(BACKGROUND);
    this.camera = new THREE.PerspectiveCamera(50, 1, 0.01, 50);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(1.2, -1.2, 0.9);
    this.controls = new THREE.OrbitControls(this.camera, canvas);
    this.controls.enableDamping = false;
    this.scene.add(new THREE.AmbientLight(0xffffff, 0.55));
    const sun = new THREE.DirectionalLight(0xffffff, 0.6);
    sun.position.set(0.4, -0.7, 1.0);
    this.scene.add(sun);
    this.beams = {};   // beam_id -> {group, version, box}
    this.tools = {};   // tool_id -> {frustum, label}
    this.operations = new THREE.Group();
    this.scene.add(this.operations);
    this.fitted = false;
    this.dirty = true;
    this.visible = false;
    conn.on('mesh', (m) => this.setMesh(m));
    conn.on('pose', (p) => this.setPose(p));
    conn.on('operations', (o) => this.setOperations(o));
    conn.on('tool_profile', (t) => this.setToolProfile(t));
    conn.on('hello', () => this.resetTools());
    window.addEventListener('resize', () => { this.dirty = true; });
    this.controls.addEventListener('change', () => { this.dirty = true; });
    // At most ~30 renders a second, and never more than half of the page's
    // time: a software-rendered headset or tablet must still read (and ack)
    // every message, or the server sends it fewer poses.
    this.renderMs = 0;
    this.nextRenderAt = 0;
    const loop = (now) => {
      if (now >= this.nextRenderAt) {
        const t0 = performance.now();
        if (this.render()) {
          this.renderMs = performance.now() - t0;
          this.nextRenderAt = now + Math.max(33, 2 * this.renderMs);
        }
      }
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  setMesh(m) {
    const old = this.beams[m.beam_id];
    if (old) { this.scene.remove(old.group); old.group.traverse((o) => o.geometry && o.geometry.dispose()); }
    const group = new THREE.Group();
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(m.vertices), 3));
    g.setIndex(new THREE.BufferAttribute(new Uint32Array(m.triangles), 1));
    g.computeVertexNormals();
    const solid = new THREE.Mesh(g, new THREE.MeshLambertMaterial({ color: BEAM_COLOR, flatShading: true,
      side: THREE.DoubleSide, polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1 }));
    group.add(solid);
    group.add(new THREE.LineSegments(new THREE.EdgesGeometry(g, 30), new THREE.LineBasicMaterial({ color: 0x4a3218 })));
    if (m.tags && m.tags.length) {
      // Tag outlines, lifted a little off the face they lie on.
      const pts = [];
      for (const t of m.tags) {
        const c = t.corners;
        for (let k = 0; k < 4; k++) {
          const a = k * 3, b = ((k + 1) % 4) * 3;
          pts.push(c[a], c[a + 1], c[a + 2], c[b], c[b + 1], c[b + 2]);
        }
      }
      const tg = new THREE.BufferGeometry();
      tg.setAttribute('position', new THREE.BufferAttribute(new Float32Array(pts), 3));
      group.add(new THREE.LineSegments(tg, new THREE.LineBasicMaterial({ color: 0x111111 })));
    }
    g.computeBoundingBox();
    this.beams[m.beam_id] = { group, version: m.map_version, box: g.boundingBox };
    this.scene.add(group);
    if (!this.fitted) this.fit(g.boundingBox);
    this.dirty = true;
  }

  // A three-quarter view from above that fits the beam (the monitor's view).
  fit(box) {
    if (box.isEmpty()) return;
    const center = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3()).length();
    this.controls.target.copy(center);
    const dir = new THREE.Vector3(0.55, -0.75, 0.65).normalize();
    this.camera.position.copy(center).addScaledVector(dir, size * 1.25 + 0.2);
    this.camera.near = Math.max(0.005, size / 200);
    this.camera.far = size * 20 + 5;
    this.camera.updateProjectionMatrix();
    this.controls.update();
    this.fitted = true;
  }

  resetTools() {
    for (const id of Object.keys(this.tools)) {
      this.scene.remove(this.tools[id].frustum);
      this.tools[id].label.remove();
    }
    this.tools = {};
  }

  toolObject(toolId) {
    let t = this.tools[toolId];
    if (t) return t;
    const info = (this.conn.hello && this.conn.hello.tools || []).find((x) => x.tool_id === toolId);
    const cam = info && info.camera;
    const hx = cam ? cam.width / 2 / cam.fx : 0.7, hy = cam ? cam.height / 2 / cam.fy : 0.45;
    const d = 0.08;
    const c = [[-hx * d, -hy * d, d], [hx * d, -hy * d, d], [hx * d, hy * d, d], [-hx * d, hy * d, d]];
    const p = [];
    for (let k = 0; k < 4; k++) {
      p.push(0, 0, 0, ...c[k]);
      p.push(...c[k], ...c[(k + 1) % 4]);
    }
    p.push(-hx * d * 0.4, -hy * d, d, 0, -hy * d * 1.6, d, 0, -hy * d * 1.6, d, hx * d * 0.4, -hy * d, d);  // "up" tick
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(p), 3));
    const frustum = new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: STATE_COLORS[0], linewidth: 2 }));
    frustum.matrixAutoUpdate = true;
    this.scene.add(frustum);
    const label = document.createElement('div');
    label.className = 'label3d';
    this.labels.appendChild(label);
    t = this.tools[toolId] = { frustum, label, pose: null };
    return t;
  }

  setPose(p) {
    const t = this.toolObject(p.tool_id);
    t.pose = p;
    t.frustum.material.color.setHex(STATE_COLORS[p.state] || STATE_COLORS[0]);
    if (p.position) {
      t.frustum.visible = true;
      t.frustum.position.set(p.position[0], p.position[1], p.position[2]);
      const q = p.orientation;
      t.frustum.quaternion.set(q[0], q[1], q[2], q[3]);
    }
    const name = window.kerf.STATE_NAMES[p.state] || p.state_name;
    t.label.textContent = p.tool_id + ' ' + name.toUpperCase();
    t.label.className = 'label3d state-' + name;
    this.dirty = true;
  }

  // Planned holes and cuts of a beam (guidance, #15), beam frame, coloured
  // by state: todo white, in_progress amber, done green.
  setOperations(o) {
    const colors = { todo: 0xf2f2f2, in_progress: 0xffb020, done: 0x3ddc84 };
    for (const c of this.operations.children.slice()) {
      this.operations.remove(c);
      c.geometry && c.geometry.dispose();
    }
    for (const h of o.holes || []) {
      const a = new THREE.Vector3(...h.start), b = new THREE.Vector3(...h.end);
      const len = a.distanceTo(b);
      const cyl = new THREE.Mesh(new THREE.CylinderGeometry(h.radius, h.radius, Math.max(len, 1e-4), 24),
        new THREE.MeshBasicMaterial({ color: colors[h.state] || colors.todo, transparent: true, opacity: 0.85,
                                      depthTest: false }));
      cyl.position.copy(a).add(b).multiplyScalar(0.5);
      cyl.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), b.clone().sub(a).normalize());
      cyl.renderOrder = 2;
      cyl.userData = { id: h.id, kind: 'hole', state: h.state };
      this.operations.add(cyl);
    }
    for (const c of o.cuts || []) {
      for (const face of c.faces || []) {
        if (face.length < 3) continue;
        const pts = [];
        for (let i = 1; i + 1 < face.length; i++) pts.push(...face[0], ...face[i], ...face[i + 1]);
        const g = new THREE.BufferGeometry();
        g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(pts), 3));
        const m = new THREE.Mesh(g, new THREE.MeshBasicMaterial({ color: colors[c.state] || colors.todo,
          transparent: true, opacity: 0.6, side: THREE.DoubleSide, depthTest: false }));
        m.renderOrder = 2;
        m.userData = { id: c.id, kind: 'cut', state: c.state };
        this.operations.add(m);
      }
    }
    this.dirty = true;
  }

  // The bit or blade of a tool (its profile, camera frame), drawn with its
  // frustum: a drill bit as a line from the tip back along the axis, a saw
  // blade as a circle in its plane.
  setToolProfile(p) {
    const t = this.toolObject(p.tool_id);
    if (t.profile) { t.frustum.remove(t.profile); t.profile.geometry.dispose(); }
    const pts = [];
    if (p.kind === 'drill' && p.tip && p.axis) {
      const tip = new THREE.Vector3(...p.tip), axis = new THREE.Vector3(...p.axis).normalize();
      const back = tip.clone().addScaledVector(axis, -(p.length || 0.1));
      pts.push(...back.toArray(), ...tip.toArray());
    } else if (p.kind === 'saw' && p.center && p.normal) {
      const c = new THREE.Vector3(...p.center), n = new THREE.Vector3(...p.normal).normalize();
      const u = new THREE.Vector3(1, 0, 0).cross(n);
      if (u.lengthSq() < 1e-6) u.set(0, 1, 0).cross(n);
      u.normalize();
      const v = n.clone().cross(u);
      for (let i = 0; i < 48; i++) {
        const a0 = i / 48 * 2 * Math.PI, a1 = (i + 1) / 48 * 2 * Math.PI;
        pts.push(...c.clone().addScaledVector(u, p.radius * Math.cos(a0)).addScaledVector(v, p.radius * Math.sin(a0)).toArray(),
                 ...c.clone().addScaledVector(u, p.radius * Math.cos(a1)).addScaledVector(v, p.radius * Math.sin(a1)).toArray());
      }
    }
    if (!pts.length) return;
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(pts), 3));
    t.profile = new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: 0xff5050 }));
    t.frustum.add(t.profile);
    this.dirty = true;
  }

  render() {
    if (!this.visible || !this.dirty) return false;
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    if (w === 0 || h === 0) return false;
    if (this.canvas.width !== Math.floor(w * this.renderer.getPixelRatio()) ||
        this.canvas.height !== Math.floor(h * this.renderer.getPixelRatio())) {
      this.renderer.setSize(w, h, false);
      this.camera.aspect = w / h;
      this.camera.updateProjectionMatrix();
    }
    this.renderer.render(this.scene, this.camera);
    for (const id of Object.keys(this.tools)) {
      const t = this.tools[id];
      if (!t.pose || !t.pose.position) { t.label.style.display = 'none'; continue; }
      const v = new THREE.Vector3(...t.pose.position).project(this.camera);
      t.label.style.display = v.z < 1 ? '' : 'none';
      t.label.style.left = ((v.x + 1) / 2 * w) + 'px';
      t.label.style.top = ((1 - v.y) / 2 * h) + 'px';
    }
    this.dirty = false;
    this.frames = (this.frames || 0) + 1;
    return true;
  }

  // For tests and tools: the view's camera (column-major 4x4 arrays, as
  // three.js stores them) and the canvas size in CSS pixels.
  cameraState() {
    this.camera.updateMatrixWorld();
    return { projection: Array.from(this.camera.projectionMatrix.elements),
             view: Array.from(this.camera.matrixWorldInverse.elements),
             width: this.canvas.clientWidth, height: this.canvas.clientHeight,
             rect: this.canvas.getBoundingClientRect().toJSON(), rendered: this.frames || 0,
             render_ms: this.renderMs, dpr: window.devicePixelRatio || 1 };
  }
}

window.kerf.View3d = View3d;
