"""JavaScript probes of the served page, for the browser tests and the latency benchmark (Playwright).

They read the page's Bokeh documents: nothing of the app depends on them.
"""

__all__ = ["FIND_JS", "RUN_PLOTTED_JS", "PLOT_BOXES_JS", "HEAT_CELLS_JS"]

#: a function ``(sel) => Element | null``: the first element of the page matching the CSS selector ``sel``,
#: looking into open shadow roots (Panel draws its panes inside them); other probes call it as ``(FIND_JS)(sel)``
FIND_JS = """(sel) => { const f = (root) => { const el = root.querySelector(sel); if (el) return el;
  for (const e of root.querySelectorAll('*')) if (e.shadowRoot) { const r = f(e.shadowRoot); if (r) return r; }
  return null; }; return f(document); }"""

#: true when the run plots of the page (hinge rotation, acceleration) have data — the aircraft's first screen
RUN_PLOTTED_JS = """() => {
  if (!window.Bokeh || !Bokeh.documents.length) return false;
  let hinge = false, acc = false;
  for (const doc of Bokeh.documents) for (const m of doc.all_models) {
    if (m.data === undefined || m.selected === undefined) continue;
    if (m.data['hinge'] !== undefined && m.data['time'] !== undefined && m.data['hinge'].length > 0) hinge = true;
    if (m.data['acceleration'] !== undefined && m.data['acceleration'].length > 0) acc = true;
  }
  return hinge && acc;
}"""

#: the page's plot frames and legend boxes in page pixels (the layout rule of the browser tests):
#: ``{"frames": [{"plot", "title", "x0", "y0", "x1", "y1"}], "legends": [{"plot", "x0", ...}]}``, from every
#: Bokeh plot view (``Bokeh.index``): a plot's frame is ``frame_view.bbox`` (canvas pixels) moved by its
#: canvas element's page position; a legend's box is its element's (Bokeh draws legends in the DOM),
#: clipped to its plot's canvas (what is drawn). Plots not shown (zero size, collapsed cards) are left out.
PLOT_BOXES_JS = """() => {
  if (!window.Bokeh || !Bokeh.index) return null;
  const box = (r) => ({x0: r.left + window.scrollX, y0: r.top + window.scrollY,
                       x1: r.right + window.scrollX, y1: r.bottom + window.scrollY});
  const frames = [], legends = [];
  const plots = [...Bokeh.index.query((v) => v.frame_view !== undefined && v.canvas_view !== undefined)];
  plots.forEach((pv, i) => {
    const cel = pv.canvas_view.el;
    if (!cel || !cel.isConnected) return;
    const c = cel.getBoundingClientRect();
    const fb = pv.frame_view.bbox;
    if (!fb || c.width < 1 || c.height < 1 || fb.width < 1 || fb.height < 1) return;
    if (cel.offsetParent === null && getComputedStyle(cel).position !== 'fixed') return;   // hidden
    const ox = c.left + window.scrollX, oy = c.top + window.scrollY;
    const title = pv.model.title && pv.model.title.text !== undefined ? String(pv.model.title.text) : '';
    frames.push({plot: i, title: title, x0: ox + fb.x0, y0: oy + fb.y0, x1: ox + fb.x1, y1: oy + fb.y1});
    const canvas = {x0: ox, y0: oy, x1: ox + c.width, y1: oy + c.height};
    for (const lv of Bokeh.index.query((v) => v.model && v.model.type === 'Legend' && v.parent === pv)) {
      if (lv.model.visible === false || !lv.model.items || lv.model.items.length === 0) continue;
      let b = null;
      if (lv.el && lv.el.isConnected) {
        const r = lv.el.getBoundingClientRect();
        if (r.width >= 1 && r.height >= 1) b = box(r);
      }
      if (b === null && lv.bbox) b = {x0: ox + lv.bbox.x0, y0: oy + lv.bbox.y0, x1: ox + lv.bbox.x1, y1: oy + lv.bbox.y1};
      if (b === null) continue;
      const clipped = {x0: Math.max(b.x0, canvas.x0), y0: Math.max(b.y0, canvas.y0),
                       x1: Math.min(b.x1, canvas.x1), y1: Math.min(b.y1, canvas.y1)};
      if (clipped.x1 - clipped.x0 < 1 || clipped.y1 - clipped.y0 < 1) continue;
      legends.push({plot: i, title: title, ...clipped, overflow: b.y1 - canvas.y1 > 1 || b.x1 - canvas.x1 > 1});
    }
  });
  return {frames: frames, legends: legends};
}"""

#: the coloured cells of the envelope map's heat layer (freeplay_app/sweep_map.py ``heat_layer``: a data source
#: with columns ``value``, ``m``, ``h``, ``note``): the number of cells with a finite value in the page's Bokeh
#: documents (the largest such source; 0 if none)
HEAT_CELLS_JS = """() => {
  if (!window.Bokeh || !Bokeh.documents.length) return 0;
  let best = 0;
  for (const doc of Bokeh.documents) for (const m of doc.all_models) {
    if (m.data === undefined || m.selected === undefined) continue;
    const d = m.data;
    if (d['value'] === undefined || d['m'] === undefined || d['h'] === undefined || d['note'] === undefined) continue;
    let n = 0;
    for (const v of d['value']) if (v !== null && Number.isFinite(Number(v))) n += 1;
    best = Math.max(best, n);
  }
  return best;
}"""
