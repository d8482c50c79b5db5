// policyc view: replays a run's trace events over the policy's graph and the lab.
// Every status shown comes from the trace (the runtime's executors report them); nothing here
// ticks a policy. The same ingest() reads the inline events of a saved page and the events of
// a live run's stream.
(function () {
  'use strict';
  var DATA = JSON.parse(document.getElementById('policyc-data').textContent);
  var STATUS = ['idle', 'running', 'success', 'failure', 'halted'];
  var CODE = { idle: 0, running: 1, success: 2, failure: 3, halted: 4 };
  var $ = function (id) { return document.getElementById(id); };
  var slider = $('slider'), play = $('play'), tickinfo = $('tickinfo'), statusline = $('statusline');
  var banner = $('banner'), speed = $('speed'), follow = $('follow'), connection = $('connection');
  var condBody = document.querySelector('#conditions tbody'), condTick = $('conditions-tick');
  var eventsList = $('events'), eventsPanel = $('events-panel'), poseInfo = $('pose');
  var graph = $('graph'), graphScroll = $('graph-scroll');

  // ---- the drawn graph
  var nodeEls = {}, shown = {};
  Array.prototype.forEach.call(graph.querySelectorAll('.node[data-id]'), function (el) {
    nodeEls[el.getAttribute('data-id')] = el;
    shown[el.getAttribute('data-id')] = 0;
  });
  var edgesByPair = {}, edgesFrom = {};
  Array.prototype.forEach.call(graph.querySelectorAll('.edge'), function (el) {
    var from = el.getAttribute('data-from'), to = el.getAttribute('data-to');
    (edgesByPair[from + '>' + to] = edgesByPair[from + '>' + to] || []).push(el);
    (edgesFrom[from] = edgesFrom[from] || []).push(el);
  });
  var idOfName = {}, nodeById = {};
  DATA.nodes.forEach(function (n) {
    nodeById[n.id] = n;
    if (n.label && !(n.label in idOfName)) idOfName[n.label] = n.id;
  });

  // ---- the model, filled by ingest()
  var M = {
    maxTick: -1, time: [], status: [], active: [], path: [],
    nodes: {}, atoms: [], atomIndex: {}, conds: [],
    poses: { t: [], x: [], y: [], yaw: [] }, cubes: [],
    transitions: {}, rows: [], marks: [], end: null, finish: null
  };
  var pendingRows = document.createDocumentFragment();

  function changes() { return { t: [], v: [] }; }
  function push(ch, tick, value) {
    var n = ch.t.length;
    if (n && ch.t[n - 1] === tick) { ch.v[n - 1] = value; return; }
    ch.t.push(tick); ch.v.push(value);
  }
  // Index of the last entry with t <= tick, or -1.
  function lastAt(ts, tick) {
    var lo = 0, hi = ts.length;
    while (lo < hi) { var mid = (lo + hi) >> 1; if (ts[mid] <= tick) lo = mid + 1; else hi = mid; }
    return lo - 1;
  }
  function valueAt(ch, tick, otherwise) {
    if (!ch) return otherwise;
    var i = lastAt(ch.t, tick);
    return i < 0 ? otherwise : ch.v[i];
  }
  // `MoveTo` of `MoveTo(cube)#2`; '' for anything that is not one of the policy's skills
  // (SELECTOR, an idle tick).
  function skillOf(label) {
    var m = /^([A-Za-z0-9_]+)(\(|#|$)/.exec(label || '');
    return m && m[1] in DATA.colours ? m[1] : '';
  }
  function fmtTime(s) { return (typeof s === 'number') ? s.toFixed(1) + ' s' : ''; }

  function row(tick, kind, filter, text) {
    var li = document.createElement('li');
    li.className = 'e-' + kind + ' f-' + filter;
    li.setAttribute('data-tick', tick);
    var t = document.createElement('span');
    t.className = 't';
    t.textContent = tick;
    li.appendChild(t);
    li.appendChild(document.createTextNode(text));
    li.title = 'tick ' + tick + ': ' + text;
    M.rows.push({ tick: tick, el: li });
    li.className += tick < cur ? ' past' : tick === cur ? ' now' : ' future';
    pendingRows.appendChild(li);
  }

  function ingest(e) {
    var tick = e.tick;
    switch (e.event) {
      case 'begin': case 'graph': case 'map': return;
      case 'statuses':
        (e.set || []).forEach(function (pair) {
          var id = pair[0];
          push(M.nodes[id] = M.nodes[id] || changes(), tick, CODE[pair[1]] || 0);
        });
        return;
      case 'tick':
        M.time[tick] = e.time; M.status[tick] = e.status; M.active[tick] = e.active; M.path[tick] = e.path || [];
        if (tick > M.maxTick) M.maxTick = tick;
        return;
      case 'condition': {
        var i = M.atomIndex[e.atom];
        var first = i === undefined;
        if (first) { i = M.atomIndex[e.atom] = M.atoms.length; M.atoms.push(e.atom); M.conds.push(changes()); }
        push(M.conds[i], tick, e.value);
        if (!first) row(tick, 'condition', 'condition', e.atom + ' became ' + e.value);
        return;
      }
      case 'pose':
        M.poses.t.push(tick); M.poses.x.push(e.x); M.poses.y.push(e.y); M.poses.yaw.push(e.yaw);
        return;
      case 'cube': {
        var c = M.cubes[e.cube] = M.cubes[e.cube] || { t: [], x: [], y: [] };
        c.t.push(tick); c.x.push(e.x); c.y.push(e.y);
        return;
      }
      case 'world':
        row(tick, 'world', 'world', (e.kind === 'disturbance' ? '⚠ ' : '• ') + e.text);
        if (e.kind === 'disturbance') M.marks.push({ tick: tick, kind: 'disturbance', text: e.text });
        return;
      case 'skill_start': row(tick, 'start', 'skill', '▶ ' + e.action + ' started (node ' + e.node + ')'); return;
      case 'skill_success': row(tick, 'success', 'skill', '✓ ' + e.action + ' succeeded'); return;
      case 'skill_failure':
        row(tick, 'failure', 'skill', '✗ ' + e.action + ' failed: ' + e.reason);
        M.marks.push({ tick: tick, kind: 'failure', text: e.action + ': ' + e.reason });
        return;
      case 'skill_cancel': row(tick, 'cancel', 'skill', '■ ' + e.action + ' cancelled: ' + e.reason); return;
      case 'cancel_requested': row(tick, 'cancel', 'skill', '■ ' + e.action + ' asked to stop: ' + e.reason); return;
      case 'cancelled': row(tick, 'cancel', 'skill', '■ ' + e.action + ' stopped (asked at tick ' + e.requested + ')'); return;
      case 'retry':
        row(tick, 'retry', 'skill', '↻ ' + e.action + ': attempt ' + e.attempt + ' of ' + e.attempts + ' after ' + e.wait + ' s');
        return;
      case 'give_up': row(tick, 'give_up', 'skill', '✗ ' + e.action + ' gave up after ' + e.attempts + ' attempts: ' + e.reason); return;
      case 'transition': {
        row(tick, 'transition', 'transition', e.from + ' → ' + e.to + (e.label ? '  [' + e.label + ']' : ''));
        var list = M.transitions[tick] = M.transitions[tick] || [];
        list.push([idOfName[e.from], idOfName[e.to]]);
        return;
      }
      case 'end':
        M.end = e.summary || {};
        return;
      default: {
        if (typeof tick !== 'number') return;
        var rest = {};
        Object.keys(e).forEach(function (k) { if (k !== 'event' && k !== 'tick') rest[k] = e[k]; });
        row(tick, 'other', 'skill', e.event + ' ' + JSON.stringify(rest));
      }
    }
  }

  // ---- rendering
  var cur = 0, activeEls = [], takenEls = [], lastRowRange = [0, 0], trailCount = -1;
  var lab = DATA.map && $('map');

  function px(x, y) {
    return [DATA.map.origin[0] + x * DATA.map.scale, DATA.map.origin[1] - y * DATA.map.scale];
  }
  function poseAt(tick) {
    var i = lastAt(M.poses.t, tick);
    if (i < 0 && M.poses.t.length) i = 0;
    return i < 0 ? null : i;
  }
  function colourOf(skill) {
    return DATA.colours[skill] || DATA.colours[''];
  }
  function skillAtPose(i) {
    var t = Math.max(0, M.poses.t[i] - 1);
    return skillOf(M.active[t] || '');
  }

  function drawTrail(last) {
    var P = M.poses;
    if (trailCount !== P.t.length) {
      trailCount = P.t.length;
      var all = [];
      for (var k = 0; k < P.t.length; k++) { var q = px(P.x[k], P.y[k]); all.push(q[0].toFixed(1) + ',' + q[1].toFixed(1)); }
      $('trail-all').innerHTML = all.length > 1 ? '<polyline points="' + all.join(' ') + '"/>' : '';
    }
    var html = '', pts = [], skill = null;
    for (var i = 0; i <= last; i++) {
      var s = skillAtPose(i), p = px(P.x[i], P.y[i]), xy = p[0].toFixed(1) + ',' + p[1].toFixed(1);
      if (s !== skill && pts.length) {
        pts.push(xy);
        html += '<polyline stroke="' + colourOf(skill) + '" points="' + pts.join(' ') + '"/>';
        pts = [];
      }
      skill = s;
      pts.push(xy);
    }
    if (pts.length > 1) html += '<polyline stroke="' + colourOf(skill) + '" points="' + pts.join(' ') + '"/>';
    $('trail').innerHTML = html;
  }

  function drawLab(t) {
    var i = poseAt(t), robot = $('robot');
    if (i === null) { robot.setAttribute('visibility', 'hidden'); return; }
    var p = px(M.poses.x[i], M.poses.y[i]), r = DATA.map.robot_radius * DATA.map.scale;
    robot.setAttribute('visibility', 'visible');
    robot.setAttribute('transform', 'translate(' + p[0].toFixed(1) + ',' + p[1].toFixed(1) + ') rotate(' + (-M.poses.yaw[i] * 180 / Math.PI).toFixed(1) + ')');
    robot.querySelector('circle').setAttribute('r', r.toFixed(1));
    robot.querySelector('line').setAttribute('x2', r.toFixed(1));
    poseInfo.textContent = 'robot at (' + M.poses.x[i].toFixed(2) + ', ' + M.poses.y[i].toFixed(2) + ') m, ' + (M.poses.yaw[i] * 180 / Math.PI).toFixed(0) + '°';
    drawTrail(i);
    Array.prototype.forEach.call(document.querySelectorAll('#cubes .cube'), function (g) {
      var n = +g.getAttribute('data-cube'), c = M.cubes[n];
      var j = c ? lastAt(c.t, t) : -1;
      if (c && j < 0) j = 0;
      if (!c) { g.setAttribute('visibility', 'hidden'); return; }
      var q = px(c.x[j], c.y[j]);
      g.setAttribute('visibility', 'visible');
      g.setAttribute('transform', 'translate(' + q[0].toFixed(1) + ',' + q[1].toFixed(1) + ')');
      var label = g.querySelector('text');
      if (!label.textContent) label.textContent = DATA.map.cubes[n] || ('cube ' + n);
    });
    var marks = '';
    M.marks.forEach(function (m) {
      if (m.tick > t) return;
      var k = poseAt(m.tick);
      if (k === null) return;
      var q = px(M.poses.x[k], M.poses.y[k]), x = q[0].toFixed(1), y = q[1].toFixed(1), now = m.tick === t ? ' now' : '';
      var title = '<title>tick ' + m.tick + ': ' + m.text.replace(/[<&]/g, ' ') + '</title>';
      if (m.kind === 'failure') {
        marks += '<g class="mark failure' + now + '" transform="translate(' + x + ',' + y + ')"><line x1="-6" y1="-6" x2="6" y2="6"/><line x1="-6" y1="6" x2="6" y2="-6"/>' + title + '</g>';
      } else {
        marks += '<path class="mark disturbance' + now + '" transform="translate(' + x + ',' + y + ')" d="M0,-9 L8,6 L-8,6 z">' + title + '</path>';
      }
    });
    $('marks').innerHTML = marks;
  }

  // Scroll the graph panel so `el` is in view (only the panel, never the page).
  function reveal(el) {
    var box = el.getBoundingClientRect(), view = graphScroll.getBoundingClientRect();
    if (box.top < view.top || box.bottom > view.bottom) graphScroll.scrollTop += (box.top + box.bottom - view.top - view.bottom) / 2;
    if (box.left < view.left || box.right > view.right) graphScroll.scrollLeft += (box.left + box.right - view.left - view.right) / 2;
  }

  function drawGraph(t, scroll) {
    for (var id in nodeEls) {
      var code = valueAt(M.nodes[id], t, 0);
      if (code !== shown[id]) { nodeEls[id].setAttribute('data-status', STATUS[code]); shown[id] = code; }
    }
    activeEls.forEach(function (el) { el.classList.remove('active'); el.classList.remove('from-current'); });
    takenEls.forEach(function (el) { el.classList.remove('taken'); });
    activeEls = []; takenEls = [];
    var path = M.path[t] || [];
    path.forEach(function (id, k) {
      var el = nodeEls[id];
      if (el) { el.classList.add('active'); activeEls.push(el); }
      if (k > 0) (edgesByPair[path[k - 1] + '>' + id] || []).forEach(function (e) { e.classList.add('active'); activeEls.push(e); });
    });
    if (DATA.shape === 'fsm' && path.length) {
      (edgesFrom[path[0]] || []).forEach(function (e) { e.classList.add('from-current'); activeEls.push(e); });
    }
    var leaf = nodeEls[path[path.length - 1]];
    if (scroll && leaf) reveal(leaf);
    (M.transitions[t] || []).forEach(function (pair) {
      (edgesByPair[pair[0] + '>' + pair[1]] || []).forEach(function (e) { e.classList.add('taken'); takenEls.push(e); });
    });
  }

  function drawConditions(t) {
    condTick.textContent = 'at tick ' + t;
    while (condBody.rows.length < M.atoms.length) {
      var tr = condBody.insertRow();
      tr.insertCell().textContent = M.atoms[condBody.rows.length - 1];
      tr.insertCell(); tr.insertCell();
    }
    M.atoms.forEach(function (atom, i) {
      var ch = M.conds[i], k = lastAt(ch.t, t), tr = condBody.rows[i];
      var value = k < 0 ? null : ch.v[k];
      var cell = tr.cells[1];
      cell.textContent = value === null ? '–' : value ? 'true' : 'false';
      cell.className = value === null ? '' : 'v-' + value;
      tr.cells[2].textContent = k < 0 ? '' : ch.t[k];
      tr.className = k >= 0 && ch.t[k] === t && t > 0 ? 'changed' : '';
    });
  }

  function firstRowAt(tick) {
    var lo = 0, hi = M.rows.length;
    while (lo < hi) { var mid = (lo + hi) >> 1; if (M.rows[mid].tick < tick) lo = mid + 1; else hi = mid; }
    return lo;
  }
  function drawEvents(t, scroll) {
    if (pendingRows.childNodes.length) eventsList.appendChild(pendingRows);
    var lo = firstRowAt(t), hi = firstRowAt(t + 1);
    var from = Math.min(lo, lastRowRange[0]), to = Math.max(hi, lastRowRange[1]);
    for (var i = from; i < to && i < M.rows.length; i++) {
      var r = M.rows[i], base = r.el.className.replace(/ (past|now|future)$/, '');
      r.el.className = base + (r.tick < t ? ' past' : r.tick === t ? ' now' : ' future');
    }
    lastRowRange = [lo, hi];
    if (scroll && M.rows.length) {
      var el = M.rows[Math.min(lo, M.rows.length - 1)].el;
      var top = el.offsetTop - eventsPanel.offsetTop;
      if (top < eventsPanel.scrollTop + 40 || top > eventsPanel.scrollTop + eventsPanel.clientHeight - 40) {
        eventsPanel.scrollTop = Math.max(0, top - eventsPanel.clientHeight / 2);
      }
    }
  }

  function drawInfo(t) {
    var max = Math.max(M.maxTick, 0);
    slider.max = max;
    slider.value = t;
    tickinfo.textContent = 'tick ' + t + ' / ' + max + (M.time[t] !== undefined ? ' · ' + fmtTime(M.time[t]) : '');
    var line = '';
    if (M.status[t] !== undefined) {
      line = 'policy returned <b>' + M.status[t] + '</b>';
      if (M.active[t]) line += ' · active <b>' + escapeHtml(M.active[t]) + '</b>';
      var path = M.path[t] || [];
      if (path.length > 1) line += ' · path ' + path.join(' → ');
    }
    statusline.innerHTML = line;
    if (M.end) {
      banner.textContent = 'outcome: ' + M.end.outcome + ' — ' + (M.end.reason || '') + ' (' + M.end.ticks + ' ticks)';
      banner.className = M.end.outcome === 'success' ? 'success' : 'failure';
    } else if (M.finish === 'stopped' || (!DATA.live && M.maxTick >= 0)) {
      banner.textContent = 'the run was stopped at tick ' + Math.max(M.maxTick, 0) + ' (no outcome)';
      banner.className = 'stopped';
    }
    document.body.setAttribute('data-tick', t);
  }
  function escapeHtml(s) { return String(s).replace(/[&<>"]/g, function (c) { return '&#' + c.charCodeAt(0) + ';'; }); }

  var scheduled = false, scrollNext = false, hashTimer = null;
  function render(scroll) {
    var t = Math.max(0, Math.min(cur, Math.max(M.maxTick, 0)));
    cur = t;
    drawInfo(t);
    drawGraph(t, scroll);
    drawConditions(t);
    drawEvents(t, scroll);
    if (lab) drawLab(t);
    if (hashTimer === null) {
      hashTimer = setTimeout(function () {
        hashTimer = null;
        try { history.replaceState(null, '', '#tick=' + cur); } catch (err) { /* a file page may refuse */ }
      }, 150);
    }
  }
  function schedule(scroll) {
    scrollNext = scrollNext || scroll;
    if (scheduled) return;
    scheduled = true;
    requestAnimationFrame(function () { scheduled = false; var s = scrollNext; scrollNext = false; render(s); });
  }
  function setTick(t, scroll) { cur = Math.max(0, Math.min(t | 0, Math.max(M.maxTick, 0))); schedule(scroll); }

  // ---- controls
  var playing = false, lastFrame = 0, carry = 0;
  function frame(now) {
    if (!playing) return;
    var dt = lastFrame ? now - lastFrame : 0;
    lastFrame = now;
    carry += dt * (+speed.value) / 1000;
    var n = Math.floor(carry);
    if (n > 0) {
      carry -= n;
      if (cur >= M.maxTick && !DATA.live) { stop(); return; }
      cur = Math.min(cur + n, M.maxTick);
      render(true);
    }
    requestAnimationFrame(frame);
  }
  function start() {
    if (!DATA.live && cur >= M.maxTick) cur = 0;
    playing = true; lastFrame = 0; carry = 0; play.textContent = '❚❚ pause';
    if (follow) follow.checked = false;
    requestAnimationFrame(frame);
  }
  function stop() { playing = false; play.textContent = '▶ play'; }
  play.addEventListener('click', function () { if (playing) stop(); else start(); });
  slider.addEventListener('input', function () {
    if (follow && +slider.value < M.maxTick) follow.checked = false;
    setTick(+slider.value, true);
  });
  eventsList.addEventListener('click', function (ev) {
    var li = ev.target.closest('li');
    if (li) { stop(); if (follow) follow.checked = false; setTick(+li.getAttribute('data-tick'), false); }
  });
  document.addEventListener('keydown', function (ev) {
    // A focused control keeps its keys; the focused slider steps itself (and fires `input`).
    var tag = ev.target && ev.target.tagName;
    if (ev.target !== slider && (tag === 'INPUT' || tag === 'SELECT' || tag === 'BUTTON')) return;
    if (ev.target === slider && ev.key !== ' ') return;
    if (ev.key === 'ArrowRight') { setTick(cur + (ev.shiftKey ? 10 : 1), true); ev.preventDefault(); }
    else if (ev.key === 'ArrowLeft') { setTick(cur - (ev.shiftKey ? 10 : 1), true); ev.preventDefault(); }
    else if (ev.key === ' ') { if (playing) stop(); else start(); ev.preventDefault(); }
  });
  Array.prototype.forEach.call(document.querySelectorAll('.filters input'), function (box) {
    var apply = function () { document.body.classList.toggle('hide-' + box.getAttribute('data-filter'), !box.checked); };
    box.addEventListener('change', apply);
    apply();
  });
  var zoom = 1, baseW = +graph.getAttribute('data-width'), baseH = +graph.getAttribute('data-height');
  function applyZoom() { graph.setAttribute('width', (baseW * zoom).toFixed(0)); graph.setAttribute('height', (baseH * zoom).toFixed(0)); }
  Array.prototype.forEach.call(document.querySelectorAll('[data-zoom]'), function (b) {
    b.addEventListener('click', function () {
      var z = b.getAttribute('data-zoom');
      zoom = z === 'fit' ? Math.min(1, (graphScroll.clientWidth - 4) / baseW) : Math.max(0.1, Math.min(4, zoom * +z));
      applyZoom();
    });
  });
  // A graph wider than its panel starts scaled to fit (down to half size), the rest scrolls.
  if (graphScroll.clientWidth > 0 && baseW > graphScroll.clientWidth) {
    zoom = Math.max(0.5, (graphScroll.clientWidth - 4) / baseW);
    applyZoom();
  }
  function tickFromHash() {
    var m = /tick=(\d+)/.exec(location.hash || '');
    return m ? +m[1] : null;
  }
  window.addEventListener('hashchange', function () { var t = tickFromHash(); if (t !== null && t !== cur) setTick(t, true); });

  // ---- start: replay the inline events, or follow the live stream
  var wanted = tickFromHash();
  DATA.events.forEach(ingest);
  cur = wanted !== null ? wanted : 0;
  render(true);
  if (DATA.live) {
    M.finish = null;
    var source = new EventSource('events');
    source.onopen = function () { connection.textContent = '● live'; };
    source.onerror = function () { if (!M.finish) connection.textContent = 'reconnecting…'; };
    source.onmessage = function (msg) {
      ingest(JSON.parse(msg.data));
      if (follow && follow.checked) cur = M.maxTick;
      schedule(follow && follow.checked);
    };
    source.addEventListener('done', function (msg) {
      source.close();
      M.finish = JSON.parse(msg.data).how;
      connection.textContent = M.finish === 'stopped' ? 'the run was stopped' : 'the run is over';
      schedule(false);
    });
  }
})();
