/* segswarm episode viewer: plays a recorded crossing (segswarm record) in the page.
 *
 * <div class="segswarm-viewer" data-src="_static/episodes/success.json"></div>
 * (data-src relative to the site's root). Draws the groups in the colours of
 * segswarm.render, goals as squares, every learner ringed and its sensor (r1
 * disc, r2 ring, sector lines) while it acts, its outcome from the step it came;
 * play / pause and a scrubber. The element's data-frame holds the frame shown.
 *
 * A recording is checked whole before anything is drawn (checkRecording): every
 * count, size and coordinate a finite number in range, every array as long as
 * its counts say. A file that fails shows the reason in the page (and in the
 * element's data-error) instead of a viewer, so that a corrupt or hostile file
 * can neither throw half-way through a frame nor hang the page (a loop over
 * 3e9 sensor sectors).
 */
(function () {
  "use strict";
  const PALETTE = [
    [46, 160, 67], [214, 39, 40], [31, 119, 180], [255, 187, 0], [148, 103, 189],
    [255, 127, 14], [23, 190, 207], [227, 119, 194], [140, 86, 75], [127, 127, 127],
  ];
  const FPS = 15;
  const FORMAT = "segswarm-episode/1";
  // Upper bounds, with room, of what segswarm records: n_sectors and n_groups
  // are the config's limits; the rest keep the work per frame (and the check)
  // that of a page, whatever the file claims.
  const LIMITS = {
    sectors: 360,
    groups: 64,
    robots: 100000,
    frames: 1000000,
    points: 10000000, // robot positions in all frames together
    coordinate: 1e7, // m: the world's range (1e6 m) plus the sensor's
    step: 1e7,
  };

  function shown(v) {
    const text = JSON.stringify(v);
    const s = text === undefined ? String(v) : text;
    return s.length > 40 ? `${s.slice(0, 37)}...` : s;
  }

  function fail(field, what, v) {
    throw new Error(`${field} must be ${what}: got ${shown(v)}`);
  }

  const isInt = (v, lo, hi) => Number.isInteger(v) && v >= lo && v <= hi;
  const isNum = (v, lo, hi) =>
    typeof v === "number" && Number.isFinite(v) && v >= lo && v <= hi;

  function list(field, v, lo, hi) {
    if (!Array.isArray(v) || v.length < lo || v.length > hi) {
      const size = lo === hi ? `${lo}` : `${lo} to ${hi}`;
      fail(field, `an array of ${size} items`, Array.isArray(v) ? `${v.length} items` : v);
    }
    return v;
  }

  function point(field, p) {
    const c = LIMITS.coordinate;
    if (!Array.isArray(p) || p.length !== 2 || !isNum(p[0], -c, c) || !isNum(p[1], -c, c)) {
      fail(field, `a point [x, y] of finite numbers within ±${c}`, p);
    }
  }

  function checkRecording(doc) {
    if (doc === null || typeof doc !== "object" || Array.isArray(doc)) {
      fail("the document", "a JSON object", doc);
    }
    if (doc.format !== FORMAT) fail("format", `"${FORMAT}"`, doc.format);
    for (const key of ["setup", "policy", "learner_policy"]) {
      if (typeof doc[key] !== "string") fail(key, "a string", doc[key]);
    }
    if (!(doc.seed === null || Number.isInteger(doc.seed))) {
      fail("seed", "an integer or null", doc.seed);
    }
    if (!isInt(doc.n_sectors, 1, LIMITS.sectors)) {
      fail("n_sectors", `an integer in [1, ${LIMITS.sectors}]`, doc.n_sectors);
    }
    for (const key of ["r1", "r2", "robot_radius", "extent"]) {
      if (!isNum(doc[key], 0, LIMITS.coordinate) || doc[key] === 0) {
        fail(key, `a number in (0, ${LIMITS.coordinate}]`, doc[key]);
      }
    }
    const goals = list("goals", doc.goals, 1, LIMITS.groups);
    goals.forEach((g, i) => point(`goals[${i}]`, g));
    const groups = list("groups", doc.groups, 1, LIMITS.robots);
    groups.forEach((g, i) => {
      if (!isInt(g, 0, goals.length - 1)) {
        fail(`groups[${i}]`, `a group index in [0, ${goals.length - 1}] (one goal each)`, g);
      }
    });
    const n = groups.length;
    const learners = list("learners", doc.learners, 0, n);
    learners.forEach((r, k) => {
      if (!isInt(r, 0, n - 1)) fail(`learners[${k}]`, `a robot index in [0, ${n - 1}]`, r);
    });
    const k = learners.length;
    const agents = list("agents", doc.agents, k, k);
    agents.forEach((a, i) => {
      if (typeof a !== "string") fail(`agents[${i}]`, "a string", a);
    });
    const outcomes = doc.outcomes;
    if (outcomes === null || typeof outcomes !== "object" || Array.isArray(outcomes)) {
      fail("outcomes", "an object", outcomes);
    }
    for (const [agent, o] of Object.entries(outcomes)) {
      const field = `outcomes[${shown(agent)}]`;
      if (!agents.includes(agent)) fail(field, "the outcome of one of the agents", agent);
      if (o === null || typeof o !== "object" || typeof o.outcome !== "string") {
        fail(field, "{outcome: string, step: integer}", o);
      }
      if (!isInt(o.step, 0, LIMITS.step)) {
        fail(`${field}.step`, `an integer in [0, ${LIMITS.step}]`, o.step);
      }
    }
    const frames = list("frames", doc.frames, 1, LIMITS.frames);
    if (frames.length * n > LIMITS.points) {
      fail("frames", `at most ${LIMITS.points} robot positions in all`, frames.length * n);
    }
    frames.forEach((f, t) => {
      const field = `frames[${t}]`;
      if (f === null || typeof f !== "object") fail(field, "an object", f);
      if (!isInt(f.step, 0, LIMITS.step)) {
        fail(`${field}.step`, `an integer in [0, ${LIMITS.step}]`, f.step);
      }
      list(`${field}.pos`, f.pos, n, n).forEach((p, i) => point(`${field}.pos[${i}]`, p));
      list(`${field}.active`, f.active, k, k).forEach((a, j) => {
        if (typeof a !== "boolean") fail(`${field}.active[${j}]`, "true or false", a);
      });
    });
    return doc;
  }

  function colour(g) {
    const base = PALETTE[g % PALETTE.length];
    const shade = Math.pow(0.75, Math.floor(g / PALETTE.length));
    return `rgb(${base.map((c) => Math.floor(c * shade)).join(",")})`;
  }

  function siteRoot() {
    const root = document.documentElement.dataset.content_root;
    return root ? new URL(root, window.location.href) : new URL(".", window.location.href);
  }

  class Viewer {
    constructor(el) {
      this.el = el;
      this.timer = null;
      this.index = 0;
      const url = new URL(el.dataset.src, siteRoot());
      fetch(url)
        .then((r) => {
          if (!r.ok) throw new Error(`HTTP ${r.status}`);
          return r.json();
        })
        .then((doc) => this.init(doc))
        .catch((err) => {
          el.textContent = `episode viewer: ${el.dataset.src}: ${err.message}`;
          el.dataset.error = err.message;
        });
    }

    init(doc) {
      this.doc = checkRecording(doc);
      const size = Number(this.el.dataset.size || 360);
      this.canvas = document.createElement("canvas");
      this.canvas.width = this.canvas.height = size;
      this.canvas.className = "segswarm-viewer-canvas";
      this.button = document.createElement("button");
      this.button.type = "button";
      this.button.textContent = "play";
      this.button.addEventListener("click", () => (this.timer ? this.pause() : this.play()));
      this.slider = document.createElement("input");
      this.slider.type = "range";
      this.slider.min = 0;
      this.slider.max = doc.frames.length - 1;
      this.slider.value = 0;
      this.slider.setAttribute("aria-label", "step");
      this.slider.addEventListener("input", () => {
        this.pause();
        this.show(Number(this.slider.value));
      });
      const controls = document.createElement("div");
      controls.className = "segswarm-viewer-controls";
      controls.append(this.button, this.slider);
      const caption = document.createElement("div");
      caption.className = "segswarm-viewer-caption";
      caption.textContent =
        `${doc.setup}, seed ${doc.seed}, learner: ${doc.learner_policy}, ` +
        `swarm: ${doc.policy}`;
      this.el.replaceChildren(this.canvas, controls, caption);
      this.show(0);
      this.el.dataset.ready = "1";
    }

    play() {
      if (this.index >= this.doc.frames.length - 1) this.show(0);
      this.button.textContent = "pause";
      this.timer = window.setInterval(() => {
        if (this.index >= this.doc.frames.length - 1) {
          this.pause();
        } else {
          this.show(this.index + 1);
        }
      }, 1000 / FPS);
    }

    pause() {
      if (this.timer) window.clearInterval(this.timer);
      this.timer = null;
      this.button.textContent = "play";
    }

    show(i) {
      this.index = i;
      this.slider.value = i;
      this.el.dataset.frame = String(i);
      this.draw(this.doc.frames[i]);
    }

    draw(frame) {
      const doc = this.doc;
      const ctx = this.canvas.getContext("2d");
      const size = this.canvas.width;
      const scale = size / (2 * doc.extent);
      const px = (p) => [(p[0] + doc.extent) * scale, (doc.extent - p[1]) * scale];
      ctx.fillStyle = "#fff";
      ctx.fillRect(0, 0, size, size);
      // Sensors of the learners still acting: r2 ring, r1 disc, sector lines.
      doc.learners.forEach((robot, k) => {
        if (!frame.active[k]) return;
        const [x, y] = px(frame.pos[robot]);
        ctx.fillStyle = "rgba(0,0,0,0.09)";
        ctx.beginPath();
        ctx.arc(x, y, doc.r2 * scale, 0, 2 * Math.PI);
        ctx.fill();
        ctx.fillStyle = "rgba(0,0,0,0.13)";
        ctx.beginPath();
        ctx.arc(x, y, doc.r1 * scale, 0, 2 * Math.PI);
        ctx.fill();
        ctx.strokeStyle = "rgba(0,0,0,0.3)";
        ctx.lineWidth = 1;
        for (let j = 0; j < doc.n_sectors; j++) {
          const a = -Math.PI + (j * 2 * Math.PI) / doc.n_sectors;
          ctx.beginPath();
          ctx.moveTo(x, y);
          ctx.lineTo(x + doc.r2 * scale * Math.cos(a), y - doc.r2 * scale * Math.sin(a));
          ctx.stroke();
        }
      });
      const half = Math.max(4, 0.25 * scale);
      doc.goals.forEach((g, i) => {
        const [x, y] = px(g);
        ctx.fillStyle = colour(i);
        ctx.fillRect(x - half, y - half, 2 * half, 2 * half);
      });
      const rad = Math.max(2, doc.robot_radius * scale);
      const live = new Set(doc.learners.filter((_, k) => frame.active[k]));
      frame.pos.forEach((p, i) => {
        const [x, y] = px(p);
        ctx.fillStyle = live.has(i) ? "#000" : colour(doc.groups[i]);
        ctx.beginPath();
        ctx.arc(x, y, rad, 0, 2 * Math.PI);
        ctx.fill();
      });
      ctx.strokeStyle = "#000";
      ctx.lineWidth = 2;
      doc.learners.forEach((robot) => {
        const [x, y] = px(frame.pos[robot]);
        ctx.beginPath();
        ctx.arc(x, y, rad + 3, 0, 2 * Math.PI);
        ctx.stroke();
      });
      ctx.fillStyle = "#000";
      ctx.font = "13px sans-serif";
      ctx.fillText(`step ${frame.step}`, 8, 16);
      doc.agents.forEach((agent, k) => {
        const o = doc.outcomes[agent];
        const text = o && frame.step >= o.step ? `${o.outcome} at step ${o.step}` : "running";
        ctx.fillText(`${agent}: ${text}`, 8, 32 + 16 * k);
      });
    }
  }

  function start() {
    document.querySelectorAll(".segswarm-viewer").forEach((el) => {
      el.segswarmViewer = new Viewer(el);
    });
  }
  if (document.readyState === "loading") {
    document.addEventListener("DOMContentLoaded", start);
  } else {
    start();
  }
})();
