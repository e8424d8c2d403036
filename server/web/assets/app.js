// Routes the single page by its path: /3d (also /), /ar/<tool>, /status.
'use strict';

(function () {
  const k = window.kerf;
  const conn = new k.KerfConnection();
  k.conn = conn;
  k.stats = conn.stats;
  k.view3d = new k.View3d(document.getElementById('view3d'), document.getElementById('labels3d'), conn);
  k.ar = new k.ArView(conn);
  k.statusPage = new k.StatusPage(conn);

  function page() {
    const p = location.pathname;
    if (p.startsWith('/ar/')) return { name: 'ar', tool: decodeURIComponent(p.slice(4)) };
    if (p === '/status') return { name: 'status' };
    return { name: '3d' };
  }

  function show() {
    const p = page();
    for (const id of ['3d', 'ar', 'status']) document.getElementById('page-' + id).hidden = id !== p.name;
    for (const a of document.querySelectorAll('nav a')) {
      a.classList.toggle('active', a.getAttribute('href') === location.pathname ||
                                   (p.name === '3d' && a.dataset.page === '3d'));
    }
    k.view3d.visible = p.name === '3d';
    k.view3d.dirty = true;
    if (p.name === 'ar') k.ar.open(p.tool); else if (k.ar.tool) k.ar.close();
    document.title = 'Kerf - ' + (p.name === 'ar' ? 'AR ' + p.tool : p.name);
  }

  // In-page navigation keeps the connection (and the mesh) across pages.
  document.addEventListener('click', (e) => {
    const a = e.target.closest && e.target.closest('nav a');
    if (!a) return;
    e.preventDefault();
    history.pushState(null, '', a.getAttribute('href'));
    show();
  });
  window.addEventListener('popstate', show);

  conn.on('hello', (h) => {
    const nav = document.getElementById('nav-ar');
    nav.textContent = '';
    for (const t of h.tools) {
      if (!t.ar) continue;
      const a = document.createElement('a');
      a.href = '/ar/' + encodeURIComponent(t.tool_id);
      a.textContent = 'AR ' + t.tool_id;
      nav.appendChild(a);
    }
    show();
  });
  conn.on('link', (up) => {
    const el = document.getElementById('link');
    el.textContent = up ? 'live' : 'reconnecting';
    el.className = 'pill ' + (up ? 'ok' : 'bad');
  });
  show();
  conn.connect();
})();
