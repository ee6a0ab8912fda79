// The match player: draws replays (understudy.report.replay's compact JSON) on a canvas, the
// field from above. One file, no dependencies, no build step: /ui/matches/{id} loads it, and the
// demo's report.html carries it inline with its matches' JSON, so it opens from disk.
//
// Every element with class "replay-group" becomes one player: one set of controls (play/pause,
// speed, scrubber, view cones) for the replays inside it (class "replay", side by side), all at
// the same frame. A replay's JSON comes from data-src (fetched) or from the script element that
// data-inline names (type application/json). For the tests, window.understudyReplay holds the
// groups: group.seek(frame), group.frame, panel.drawn (what the last draw put where, in field
// metres) and loadMs (from navigation start to every replay drawn).
(function () {
  "use strict";

  var FIELD_X = 52.5, FIELD_Y = 34, MARGIN = 4;
  var COLOURS = { l: "#f2c14e", r: "#4ea3f2" };
  var GOALIE = { l: "#c98a00", r: "#1d6fc4" };
  var SPEEDS = [0.5, 1, 2, 4, 10, 25];
  var CYCLES_PER_S = 10; // the server's 100 ms cycle: speed 1 is real time
  var CONE_M = 30;

  function undelta(deltas) {
    var out = new Int32Array(deltas.length), total = 0;
    for (var i = 0; i < deltas.length; i++) { total += deltas[i]; out[i] = total; }
    return out;
  }

  function unchange(changes, n) {
    var out = new Int32Array(n), at = 0, value = 0;
    for (var i = 0; i < n; i++) {
      while (at < changes.length && changes[at][0] === i) { value = changes[at][1]; at++; }
      out[i] = value;
    }
    return out;
  }

  function perFrame(flat, stride, n, pick) {
    // flat (frame delta, ...) groups of `stride` as an array of n entries (null where none)
    var out = new Array(n).fill(null), frame = 0;
    for (var i = 0; i + stride <= flat.length; i += stride) {
      frame += flat[i];
      if (frame >= 0 && frame < n) { out[frame] = pick(flat, i); }
    }
    return out;
  }

  function decode(data) {
    if (data.format !== 1) { throw new Error("replay format " + data.format + ", not 1"); }
    var times = undelta(data.t), n = times.length, texts = data.texts;
    var players = data.players.map(function (p) {
      var off = new Uint8Array(n);
      p.off.forEach(function (r) { off.fill(1, r[0], r[1]); });
      return {
        side: p.s, unum: p.n, goalie: !!p.g, off: off,
        x: undelta(p.x), y: undelta(p.y), body: undelta(p.b),
        neck: unchange(p.h, n), view: unchange(p.w, n),
        commands: perFrame(p.c, 2, n, function (a, i) { return texts[a[i + 1]]; }),
        originals: perFrame(p.o, 3, n, function (a, i) {
          return { text: texts[a[i + 1]], agrees: a[i + 2] === 1 };
        }),
        hasOriginals: p.o.length > 0,
      };
    });
    return {
      teams: data.teams, times: times, n: n, bx: undelta(data.bx), by: undelta(data.by),
      modes: unchange(data.modes.map(function (m, i) { return [m[0], i]; }), n),
      modeNames: data.modes.map(function (m) { return m[1]; }),
      scores: data.scores, players: players,
    };
  }

  function el(tag, cls, text) {
    var e = document.createElement(tag);
    if (cls) { e.className = cls; }
    if (text !== undefined) { e.textContent = text; }
    return e;
  }

  function scoreAt(replay, frame) {
    var s = [0, 0];
    for (var i = 0; i < replay.scores.length && replay.scores[i][0] <= frame; i++) {
      s = [replay.scores[i][1], replay.scores[i][2]];
    }
    return s;
  }

  function Panel(root, replay, label, width) {
    this.replay = replay;
    this.drawn = [];
    root.textContent = "";
    var head = el("div", "replay-head");
    this.title = el("b", "", label || (replay.teams[0] + " vs " + replay.teams[1]));
    this.status = el("span", "replay-status");
    head.appendChild(this.title);
    head.appendChild(this.status);
    root.appendChild(head);
    this.canvas = el("canvas", "replay-field");
    this.canvas.width = width;
    this.canvas.height = Math.round(width * (2 * FIELD_Y + 2 * MARGIN) / (2 * FIELD_X + 2 * MARGIN));
    root.appendChild(this.canvas);
    this.table = el("table", "replay-commands");
    root.appendChild(this.table);
    this.rows = this._rows();
  }

  Panel.prototype._rows = function () {
    var table = this.table, rows = [];
    var anyOriginal = this.replay.players.some(function (p) { return p.hasOriginals; });
    var head = el("tr");
    ["player", "command"].concat(anyOriginal ? ["original", ""] : []).forEach(function (h) {
      head.appendChild(el("th", "", h));
    });
    table.appendChild(head);
    var teams = this.replay.teams;
    this.replay.players.forEach(function (p) {
      var tr = el("tr", "side-" + p.side);
      tr.appendChild(el("td", "who", (p.side === "l" ? teams[0] : teams[1]) + " " + p.unum));
      var cmd = el("td", "cmd"), orig = el("td", "cmd original"), mark = el("td", "mark");
      tr.appendChild(cmd);
      if (anyOriginal) { tr.appendChild(orig); tr.appendChild(mark); }
      table.appendChild(tr);
      rows.push({ cmd: cmd, orig: orig, mark: mark });
    });
    return rows;
  };

  Panel.prototype.draw = function (frame, cones) {
    var r = this.replay, c = this.canvas, g = c.getContext("2d");
    var f = Math.max(0, Math.min(frame, r.n - 1));
    var scale = c.width / (2 * FIELD_X + 2 * MARGIN);
    function px(x) { return (x + FIELD_X + MARGIN) * scale; }
    function py(y) { return (y + FIELD_Y + MARGIN) * scale; }
    g.fillStyle = "#3a7d44";
    g.fillRect(0, 0, c.width, c.height);
    g.strokeStyle = "rgba(255,255,255,0.85)";
    g.lineWidth = 1.5;
    g.strokeRect(px(-FIELD_X), py(-FIELD_Y), 2 * FIELD_X * scale, 2 * FIELD_Y * scale);
    g.beginPath(); g.moveTo(px(0), py(-FIELD_Y)); g.lineTo(px(0), py(FIELD_Y)); g.stroke();
    g.beginPath(); g.arc(px(0), py(0), 9.15 * scale, 0, 2 * Math.PI); g.stroke();
    [-1, 1].forEach(function (s) {
      var x0 = s * FIELD_X, x1 = s * (FIELD_X - 16.5), x2 = s * (FIELD_X - 5.5);
      g.strokeRect(Math.min(px(x0), px(x1)), py(-20.16), 16.5 * scale, 40.32 * scale);
      g.strokeRect(Math.min(px(x0), px(x2)), py(-9.16), 5.5 * scale, 18.32 * scale);
      g.fillStyle = "#eeeeee";
      g.fillRect(s < 0 ? px(x0) - 2 * scale : px(x0), py(-7.01), 2 * scale, 14.02 * scale);
    });
    var drawn = [];
    var radius = Math.max(7, 1.2 * scale);
    r.players.forEach(function (p) {
      if (p.off[f]) { return; }
      var x = p.x[f] / 100, y = p.y[f] / 100, body = p.body[f] * Math.PI / 180;
      var face = (p.body[f] + p.neck[f]) * Math.PI / 180, half = p.view[f] / 2 * Math.PI / 180;
      if (cones) {
        g.fillStyle = p.side === "l" ? "rgba(242,193,78,0.16)" : "rgba(78,163,242,0.16)";
        g.beginPath();
        g.moveTo(px(x), py(y));
        g.arc(px(x), py(y), CONE_M * scale, face - half, face + half);
        g.closePath();
        g.fill();
      }
      g.fillStyle = p.goalie ? GOALIE[p.side] : COLOURS[p.side];
      g.strokeStyle = "#111111";
      g.lineWidth = 1;
      g.beginPath(); g.arc(px(x), py(y), radius, 0, 2 * Math.PI); g.fill(); g.stroke();
      g.beginPath();
      g.moveTo(px(x), py(y));
      g.lineTo(px(x) + Math.cos(body) * radius * 1.8, py(y) + Math.sin(body) * radius * 1.8);
      g.lineWidth = 2;
      g.stroke();
      g.fillStyle = "#111111";
      g.font = "bold " + Math.round(radius * 1.2) + "px sans-serif";
      g.textAlign = "center";
      g.textBaseline = "middle";
      g.fillText(String(p.unum), px(x), py(y) + 0.5);
      drawn.push({ side: p.side, unum: p.unum, x: x, y: y, body: p.body[f] });
    });
    var bx = r.bx[f] / 100, by = r.by[f] / 100;
    g.fillStyle = "#ffffff";
    g.strokeStyle = "#000000";
    g.beginPath(); g.arc(px(bx), py(by), Math.max(3, 0.6 * scale), 0, 2 * Math.PI); g.fill(); g.stroke();
    this.drawn = { cycle: r.times[f], ball: { x: bx, y: by }, players: drawn };
    var s = scoreAt(r, f);
    this.status.textContent = r.teams[0] + " " + s[0] + " : " + s[1] + " " + r.teams[1] +
      " \u00b7 " + r.modeNames[r.modes[f]] + " \u00b7 cycle " + r.times[f];
    c.setAttribute("data-cycle", String(r.times[f]));
    var rows = this.rows;
    r.players.forEach(function (p, i) {
      var o = p.originals[f];
      rows[i].cmd.textContent = p.commands[f] || "";
      rows[i].orig.textContent = o ? o.text : "";
      rows[i].mark.textContent = o ? (o.agrees ? "=" : "\u2260") : "";
      rows[i].mark.className = "mark" + (o && !o.agrees ? " differs" : "");
    });
  };

  function Group(root, sources) {
    var self = this;
    this.root = root;
    this.panels = [];
    this.frame = 0;
    this.playing = false;
    this.speed = 1;
    this.ready = Promise.all(sources.map(function (s) { return s.load(); })).then(function (data) {
      root.textContent = "";
      self._controls();
      var row = el("div", "replay-row");
      root.appendChild(row);
      data.forEach(function (d, i) {
        var box = el("div", "replay");
        row.appendChild(box);
        // two fit beside each other on a laptop's screen
        self.panels.push(new Panel(box, decode(d), sources[i].label, data.length > 1 ? 560 : 900));
      });
      self.frames = Math.max.apply(null, self.panels.map(function (p) { return p.replay.n; }));
      self.scrubber.max = String(self.frames - 1);
      self.seek(0);
    });
  }

  Group.prototype._controls = function () {
    var self = this, bar = el("div", "replay-controls");
    this.button = el("button", "", "\u25b6 play");
    this.button.type = "button";
    this.button.addEventListener("click", function () { self.toggle(); });
    var back = el("button", "", "\u25c0"), next = el("button", "", "\u25b6|");
    back.type = next.type = "button";
    back.addEventListener("click", function () { self.pause(); self.seek(self.frame - 1); });
    next.addEventListener("click", function () { self.pause(); self.seek(self.frame + 1); });
    var speed = el("select", "replay-speed");
    SPEEDS.forEach(function (s) {
      var o = el("option", "", s + "\u00d7");
      o.value = String(s);
      if (s === 1) { o.selected = true; }
      speed.appendChild(o);
    });
    speed.addEventListener("change", function () { self.speed = Number(speed.value); });
    this.scrubber = el("input", "replay-scrubber");
    this.scrubber.type = "range";
    this.scrubber.min = "0";
    this.scrubber.addEventListener("input", function () { self.seek(Number(self.scrubber.value)); });
    var cone = el("label", "replay-cone"), box = el("input");
    box.type = "checkbox";
    box.addEventListener("change", function () { self.cones = box.checked; self.seek(self.frame); });
    cone.appendChild(box);
    cone.appendChild(document.createTextNode(" view cones"));
    this.coneBox = box;
    [this.button, back, next, speed, this.scrubber, cone].forEach(function (e) { bar.appendChild(e); });
    this.root.appendChild(bar);
  };

  Group.prototype.seek = function (frame) {
    this.frame = Math.max(0, Math.min(Math.round(frame), this.frames - 1));
    this.scrubber.value = String(this.frame);
    var self = this;
    this.panels.forEach(function (p) { p.draw(self.frame, self.cones); });
    this.root.setAttribute("data-frame", String(this.frame));
  };

  Group.prototype.toggle = function () { if (this.playing) { this.pause(); } else { this.play(); } };

  Group.prototype.pause = function () {
    this.playing = false;
    this.button.textContent = "\u25b6 play";
  };

  Group.prototype.play = function () {
    var self = this, last = null, carry = 0;
    if (this.frame >= this.frames - 1) { this.seek(0); }
    this.playing = true;
    this.button.textContent = "\u275a\u275a pause";
    function step(now) {
      if (!self.playing) { return; }
      if (last !== null) {
        carry += (now - last) / 1000 * CYCLES_PER_S * self.speed;
        var whole = Math.floor(carry);
        if (whole > 0) {
          carry -= whole;
          self.seek(self.frame + whole);
          if (self.frame >= self.frames - 1) { self.pause(); return; }
        }
      }
      last = now;
      requestAnimationFrame(step);
    }
    requestAnimationFrame(step);
  };

  function sourcesOf(root) {
    return Array.prototype.map.call(root.querySelectorAll("[data-src], [data-inline]"), function (e) {
      var label = e.getAttribute("data-label") || "";
      if (e.hasAttribute("data-inline")) {
        var script = document.getElementById(e.getAttribute("data-inline"));
        return { label: label, load: function () { return Promise.resolve(JSON.parse(script.textContent)); } };
      }
      return {
        label: label,
        load: function () {
          return fetch(e.getAttribute("data-src"), { credentials: "same-origin" }).then(function (r) {
            if (!r.ok) { throw new Error(e.getAttribute("data-src") + ": " + r.status); }
            return r.json();
          });
        },
      };
    });
  }

  function start() {
    var groups = Array.prototype.map.call(document.querySelectorAll(".replay-group"), function (root) {
      return new Group(root, sourcesOf(root));
    });
    var state = { groups: groups, loadMs: null, decode: decode };
    window.understudyReplay = state;
    Promise.all(groups.map(function (g) { return g.ready; })).then(function () {
      state.loadMs = performance.now();
      document.documentElement.setAttribute("data-replays-ready", "1");
    }, function (e) {
      document.documentElement.setAttribute("data-replays-ready", "failed");
      groups.forEach(function (g) { g.root.textContent = "the replay could not be loaded: " + e.message; });
    });
  }

  if (document.readyState === "loading") {
    document.addEventListener("DOMContentLoaded", start);
  } else {
    start();
  }
})();
