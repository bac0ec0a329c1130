// SPDX-License-Identifier: MIT
// The interactive 3-D view of a registered pair in gmf's HTML reports (point_viewer.hpp), written
// here on plain WebGL 1 so that a report stays one offline file with no library inside. Each
// <div class="gmf-viewer"> holds a JSON <script> with the two clouds (little-endian float32 xyz,
// base64) and the poses to show the source at; buttons switch between the poses. Drag to orbit,
// shift-drag or right-drag to pan, the wheel to zoom, a double click to reset.
(function () {
  "use strict";

  function decodeFloats(b64) {
    var bin = atob(b64), bytes = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; ++i) bytes[i] = bin.charCodeAt(i);
    return new Float32Array(bytes.buffer);
  }

  // Column-major 4x4 products, as WebGL takes them.
  function mul(a, b) {
    var r = new Float32Array(16);
    for (var c = 0; c < 4; ++c)
      for (var row = 0; row < 4; ++row) {
        var s = 0;
        for (var k = 0; k < 4; ++k) s += a[k * 4 + row] * b[c * 4 + k];
        r[c * 4 + row] = s;
      }
    return r;
  }
  function fromRowMajor(m) {
    var r = new Float32Array(16);
    for (var row = 0; row < 4; ++row)
      for (var c = 0; c < 4; ++c) r[c * 4 + row] = m[row * 4 + c];
    return r;
  }
  function rotX(a) {
    var c = Math.cos(a), s = Math.sin(a);
    return new Float32Array([1, 0, 0, 0, 0, c, s, 0, 0, -s, c, 0, 0, 0, 0, 1]);
  }
  function rotY(a) {
    var c = Math.cos(a), s = Math.sin(a);
    return new Float32Array([c, 0, -s, 0, 0, 1, 0, 0, s, 0, c, 0, 0, 0, 0, 1]);
  }
  function translate(x, y, z) {
    return new Float32Array([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, x, y, z, 1]);
  }
  function perspective(fovy, aspect, near, far) {
    var f = 1 / Math.tan(fovy / 2), d = near - far;
    return new Float32Array([f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) / d, -1,
                             0, 0, 2 * far * near / d, 0]);
  }

  var VERTEX = "attribute vec3 p; uniform mat4 mvp; uniform float size;" +
               "void main() { gl_Position = mvp * vec4(p, 1.0); gl_PointSize = size; }";
  var FRAGMENT = "precision mediump float; uniform vec3 color;" +
                 "void main() { gl_FragColor = vec4(color, 1.0); }";

  function compile(gl, type, text) {
    var s = gl.createShader(type);
    gl.shaderSource(s, text);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
    return s;
  }

  function Viewer(root) {
    var data = JSON.parse(root.querySelector("script[type='application/json']").textContent);
    var canvas = root.querySelector("canvas");
    var gl = canvas.getContext("webgl", {preserveDrawingBuffer: true, antialias: false});
    if (!gl) {
      root.querySelector(".gmf-viewer-status").textContent =
          "This browser has no WebGL, so the 3-D view cannot be drawn.";
      root.setAttribute("data-drawn", "no-webgl");
      return;
    }
    var prog = gl.createProgram();
    gl.attachShader(prog, compile(gl, gl.VERTEX_SHADER, VERTEX));
    gl.attachShader(prog, compile(gl, gl.FRAGMENT_SHADER, FRAGMENT));
    gl.linkProgram(prog);
    if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(prog));
    var loc = {p: gl.getAttribLocation(prog, "p"), mvp: gl.getUniformLocation(prog, "mvp"),
               size: gl.getUniformLocation(prog, "size"),
               color: gl.getUniformLocation(prog, "color")};

    function cloud(c) {
      var xyz = decodeFloats(c.xyz), buf = gl.createBuffer();
      gl.bindBuffer(gl.ARRAY_BUFFER, buf);
      gl.bufferData(gl.ARRAY_BUFFER, xyz, gl.STATIC_DRAW);
      return {buffer: buf, count: xyz.length / 3, color: c.color};
    }
    var source = cloud(data.source), target = cloud(data.target);
    var centre = data.centre, radius = Math.max(data.radius, 1e-3);
    var pose = 0, view;
    function reset() { view = {yaw: 0, pitch: 0, zoom: 2.6, panX: 0, panY: 0}; }
    reset();

    function draw() {
      var w = canvas.clientWidth || canvas.width, h = canvas.clientHeight || canvas.height;
      if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
      gl.viewport(0, 0, canvas.width, canvas.height);
      gl.clearColor(1, 1, 1, 1);
      gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
      gl.enable(gl.DEPTH_TEST);
      gl.useProgram(prog);
      // The clouds are in a camera frame (x right, y down, z forward): look along +z, y down.
      var flip = new Float32Array([1, 0, 0, 0, 0, -1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1]);
      var orbit = mul(rotX(view.pitch), rotY(view.yaw));
      var modelView = mul(translate(view.panX * radius, view.panY * radius, -view.zoom * radius),
                          mul(orbit, mul(flip, translate(-centre[0], -centre[1], -centre[2]))));
      var proj = perspective(0.8, canvas.width / canvas.height, radius * 0.05, radius * 20);
      var vp = mul(proj, modelView);
      gl.uniform1f(loc.size, data.point_size);
      [[target, null], [source, fromRowMajor(data.poses[pose].T_tgt_src)]].forEach(function (e) {
        gl.uniformMatrix4fv(loc.mvp, false, e[1] ? mul(vp, e[1]) : vp);
        gl.uniform3fv(loc.color, e[0].color);
        gl.bindBuffer(gl.ARRAY_BUFFER, e[0].buffer);
        gl.enableVertexAttribArray(loc.p);
        gl.vertexAttribPointer(loc.p, 3, gl.FLOAT, false, 0, 0);
        gl.drawArrays(gl.POINTS, 0, e[0].count);
      });
      root.setAttribute("data-drawn", String(Number(root.getAttribute("data-drawn") || 0) + 1));
    }

    // What the report's self-check counts: pixels the clouds cover.
    root.gmfCoveredPixels = function () {
      var px = new Uint8Array(canvas.width * canvas.height * 4), n = 0;
      gl.readPixels(0, 0, canvas.width, canvas.height, gl.RGBA, gl.UNSIGNED_BYTE, px);
      for (var i = 0; i < px.length; i += 4) if (px[i] < 250 || px[i + 1] < 250 || px[i + 2] < 250) ++n;
      return n;
    };

    var buttons = root.querySelectorAll("button[data-pose]");
    function choose(k) {
      pose = k;
      for (var b = 0; b < buttons.length; ++b)
        buttons[b].setAttribute("aria-pressed", String(b === k));
      root.querySelector(".gmf-viewer-status").textContent = data.poses[k].note;
      draw();
    }
    Array.prototype.forEach.call(buttons, function (b, k) {
      b.addEventListener("click", function () { choose(k); });
    });

    var drag = null;
    canvas.addEventListener("contextmenu", function (e) { e.preventDefault(); });
    canvas.addEventListener("pointerdown", function (e) {
      drag = {x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2};
      canvas.setPointerCapture(e.pointerId);
    });
    canvas.addEventListener("pointerup", function () { drag = null; });
    canvas.addEventListener("pointermove", function (e) {
      if (!drag) return;
      var dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      drag.x = e.clientX;
      drag.y = e.clientY;
      if (drag.pan) {
        view.panX += dx / canvas.clientHeight * view.zoom;
        view.panY -= dy / canvas.clientHeight * view.zoom;
      } else {
        view.yaw += dx * 0.01;
        view.pitch = Math.max(-1.55, Math.min(1.55, view.pitch + dy * 0.01));
      }
      draw();
    });
    canvas.addEventListener("wheel", function (e) {
      e.preventDefault();
      view.zoom = Math.max(0.2, Math.min(20, view.zoom * Math.exp(e.deltaY * 0.001)));
      draw();
    }, {passive: false});
    canvas.addEventListener("dblclick", function () { reset(); draw(); });
    window.addEventListener("resize", draw);
    choose(0);
  }

  Array.prototype.forEach.call(document.querySelectorAll(".gmf-viewer"), function (root) {
    Viewer(root);
  });
})();
