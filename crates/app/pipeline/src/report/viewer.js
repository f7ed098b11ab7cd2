// fit2ear mesh viewer: a dependency-free WebGL viewer for the report page.
// Meshes come as base64 little-endian float32 positions (metres) and uint32
// indices in <script type="application/json" id="f2e-meshes">. Drag to
// orbit, wheel to zoom, double-click to reset; checkboxes toggle meshes.
(function () {
  "use strict";
  const canvas = document.getElementById("f2e-viewer");
  const data = JSON.parse(document.getElementById("f2e-meshes").textContent);
  const gl = canvas && canvas.getContext("webgl", { antialias: true });
  if (!gl) {
    if (canvas) canvas.outerHTML = "<p>WebGL is not available in this browser.</p>";
    return;
  }
  gl.getExtension("OES_element_index_uint");
  const b64 = (s, Type) => {
    const bin = atob(s);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Type(bytes.buffer);
  };
  const vs = `attribute vec3 p; attribute vec3 n; uniform mat4 mvp; uniform mat4 mv;
    varying vec3 vn; varying vec3 vp;
    void main(){ vn = mat3(mv) * n; vp = (mv * vec4(p,1.0)).xyz; gl_Position = mvp * vec4(p,1.0); }`;
  const fs = `precision mediump float; varying vec3 vn; varying vec3 vp; uniform vec3 color; uniform float alpha;
    void main(){ vec3 N = normalize(vn); if (!gl_FrontFacing) N = -N; vec3 L = normalize(vec3(0.3,0.5,1.0));
      vec3 V = normalize(-vp); vec3 H = normalize(L+V);
      float d = max(dot(N,L),0.0); float s = pow(max(dot(N,H),0.0), 40.0);
      gl_FragColor = vec4(color*(0.25+0.7*d) + vec3(0.25)*s, alpha); }`;
  const compile = (type, src) => { const s = gl.createShader(type); gl.shaderSource(s, src); gl.compileShader(s); return s; };
  const prog = gl.createProgram();
  gl.attachShader(prog, compile(gl.VERTEX_SHADER, vs));
  gl.attachShader(prog, compile(gl.FRAGMENT_SHADER, fs));
  gl.linkProgram(prog);
  gl.useProgram(prog);
  const loc = { p: gl.getAttribLocation(prog, "p"), n: gl.getAttribLocation(prog, "n"),
    mvp: gl.getUniformLocation(prog, "mvp"), mv: gl.getUniformLocation(prog, "mv"),
    color: gl.getUniformLocation(prog, "color"), alpha: gl.getUniformLocation(prog, "alpha") };
  let lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  const meshes = data.map((m) => {
    const pos = b64(m.positions, Float32Array), idx = b64(m.indices, Uint32Array);
    const nrm = new Float32Array(pos.length);
    for (let t = 0; t < idx.length; t += 3) {
      const a = idx[t] * 3, b = idx[t + 1] * 3, c = idx[t + 2] * 3;
      const ux = pos[b] - pos[a], uy = pos[b + 1] - pos[a + 1], uz = pos[b + 2] - pos[a + 2];
      const vx = pos[c] - pos[a], vy = pos[c + 1] - pos[a + 1], vz = pos[c + 2] - pos[a + 2];
      const nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
      for (const k of [a, b, c]) { nrm[k] += nx; nrm[k + 1] += ny; nrm[k + 2] += nz; }
    }
    for (let i = 0; i < pos.length; i += 3) for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], pos[i + k]); hi[k] = Math.max(hi[k], pos[i + k]); }
    const buf = (target, arr) => { const b = gl.createBuffer(); gl.bindBuffer(target, b); gl.bufferData(target, arr, gl.STATIC_DRAW); return b; };
    return { name: m.name, color: m.color, alpha: m.alpha || 1.0, visible: true, count: idx.length,
      pb: buf(gl.ARRAY_BUFFER, pos), nb: buf(gl.ARRAY_BUFFER, nrm), ib: buf(gl.ELEMENT_ARRAY_BUFFER, idx) };
  });
  const center = [0, 1, 2].map((k) => 0.5 * (lo[k] + hi[k]));
  const radius = Math.max(1e-3, 0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]));
  let yaw = 0.6, pitch = 0.3, dist = 3.0 * radius;
  const mul = (a, b) => { const r = new Float32Array(16); for (let i = 0; i < 4; i++) for (let j = 0; j < 4; j++) { let s = 0; for (let k = 0; k < 4; k++) s += a[k * 4 + j] * b[i * 4 + k]; r[i * 4 + j] = s; } return r; };
  function draw() {
    const w = canvas.clientWidth, h = canvas.clientHeight;
    if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
    gl.viewport(0, 0, w, h);
    gl.clearColor(0.96, 0.96, 0.97, 1); gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST); gl.enable(gl.BLEND); gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
    const cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
    // view = Rx(pitch) * Ry(yaw) * T(-center), then pushed back by dist (column-major)
    const ry = [cy, 0, -sy, 0, 0, 1, 0, 0, sy, 0, cy, 0, 0, 0, 0, 1];
    const rx = [1, 0, 0, 0, 0, cp, sp, 0, 0, -sp, cp, 0, 0, 0, 0, 1];
    const t = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -center[0], -center[1], -center[2], 1];
    const back = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -dist, 1];
    const mv = mul(back, mul(rx, mul(ry, t)));
    const f = 1 / Math.tan(0.35), near = dist / 100, far = dist * 10, asp = w / Math.max(1, h);
    const proj = [f / asp, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) / (near - far), -1, 0, 0, 2 * far * near / (near - far), 0];
    const mvp = mul(proj, mv);
    gl.uniformMatrix4fv(loc.mv, false, mv); gl.uniformMatrix4fv(loc.mvp, false, mvp);
    for (const m of meshes) {
      if (!m.visible) continue;
      gl.uniform3fv(loc.color, m.color); gl.uniform1f(loc.alpha, m.alpha);
      gl.bindBuffer(gl.ARRAY_BUFFER, m.pb); gl.enableVertexAttribArray(loc.p); gl.vertexAttribPointer(loc.p, 3, gl.FLOAT, false, 0, 0);
      gl.bindBuffer(gl.ARRAY_BUFFER, m.nb); gl.enableVertexAttribArray(loc.n); gl.vertexAttribPointer(loc.n, 3, gl.FLOAT, false, 0, 0);
      gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, m.ib); gl.drawElements(gl.TRIANGLES, m.count, gl.UNSIGNED_INT, 0);
    }
  }
  let drag = null;
  canvas.addEventListener("mousedown", (e) => { drag = [e.clientX, e.clientY]; });
  window.addEventListener("mouseup", () => { drag = null; });
  window.addEventListener("mousemove", (e) => {
    if (!drag) return;
    yaw += (e.clientX - drag[0]) * 0.01; pitch = Math.max(-1.5, Math.min(1.5, pitch + (e.clientY - drag[1]) * 0.01));
    drag = [e.clientX, e.clientY]; draw();
  });
  canvas.addEventListener("wheel", (e) => { e.preventDefault(); dist *= Math.exp(e.deltaY * 0.001); draw(); }, { passive: false });
  canvas.addEventListener("dblclick", () => { yaw = 0.6; pitch = 0.3; dist = 3.0 * radius; draw(); });
  const controls = document.getElementById("f2e-viewer-controls");
  meshes.forEach((m) => {
    const label = document.createElement("label");
    const box = document.createElement("input");
    box.type = "checkbox"; box.checked = true;
    box.addEventListener("change", () => { m.visible = box.checked; draw(); });
    label.appendChild(box); label.appendChild(document.createTextNode(" " + m.name + " "));
    controls.appendChild(label);
  });
  window.addEventListener("resize", draw);
  draw();
  window.f2eViewerReady = true;
})();
