/* segswarm episode viewer: plays a recorded crossing (segswarm record) in the page.
 *
 * <div class="segswarm-viewer" data-src="_static/episodes/success.json"></div>
 * (data-src relative to the site's root). Draws the groups in the colours of
 * segswarm.render, goals as squares, every learner ringed and its sensor (r1
 * disc, r2 ring, sector lines) while it acts, its outcome from the step it came;
 * play / pause and a scrubber. The element's data-frame holds the frame shown.
 */
(function () {
  "use strict";
  const PALETTE = [
    [46, 160, 67], [214, 39, 40], [31, 119, 180], [255, 187, 0], [148, 103, 189],
    [255, 127, 14], [23, 190, 207], [227, 119, 194], [140, 86, 75], [127, 127, 127],
  ];
  const FPS = 15;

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
          if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
          return r.json();
        })
        .then((doc) => this.init(doc))
        .catch((err) => {
          el.textContent = `episode viewer: ${err.message}`;
          el.dataset.error = err.message;
        });
    }

    init(doc) {
      if (doc.format !== "segswarm-episode/1") {
        throw new Error(`unknown episode format ${doc.format}`);
      }
      this.doc = doc;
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
