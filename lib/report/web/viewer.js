// The 3D viewers of a photo's page of the batch report (lib/report): one per
// <canvas class="viewer" data-mesh="name" data-fov="degrees">, with the mesh that the page's
// <script> files put into DEFRECON_MESHES (lib/report/mesh_script.h; file:// pages may not
// fetch). A classic script, after three.min.js and OrbitControls.js. One WebGL renderer draws
// every view of the page and each view's canvas gets a copy: a page with several objects
// pays for one WebGL context and one set of shaders (without a GPU, most of its opening time).
(function () {
  'use strict';

  function decode(base64, Type) {
    const text = atob(base64);
    const bytes = new Uint8Array(text.length);
    for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
    return new Type(bytes.buffer);
  }

  // Quality 0 red, 0.5 amber, 1 green (the legend's gradient in report.css).
  function qualityColours(quality) {
    const colours = new Float32Array(quality.length * 3);
    for (let i = 0; i < quality.length; i++) {
      const q = quality[i] / 255;
      const c = new THREE.Color().setHSL(q / 3, 0.75, 0.45);
      colours.set([c.r, c.g, c.b], 3 * i);
    }
    return colours;
  }

  let shared = null;
  function renderer() {
    if (!shared) {
      shared = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true});
      shared.setClearColor(0xf4f5f7, 1);
    }
    return shared;
  }

  function show(canvas, mesh) {
    const ratio = window.devicePixelRatio || 1;
    canvas.width = Math.round((canvas.clientWidth || canvas.width) * ratio);
    canvas.height = Math.round((canvas.clientHeight || canvas.height) * ratio);
    const view = canvas.getContext('2d');

    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(decode(mesh.positions, Float32Array), 3));
    const Index = mesh.index_bytes === 4 ? Uint32Array : Uint16Array;
    geometry.setIndex(new THREE.BufferAttribute(decode(mesh.indices, Index), 1));
    geometry.computeVertexNormals();
    geometry.computeBoundingSphere();
    let material;
    if (mesh.quality) {
      geometry.setAttribute('color', new THREE.BufferAttribute(qualityColours(decode(mesh.quality, Uint8Array)), 3));
      material = new THREE.MeshLambertMaterial({vertexColors: true, side: THREE.DoubleSide});
    } else {
      material = new THREE.MeshLambertMaterial({color: 0x8fa9c8, side: THREE.DoubleSide});
    }
    const scene = new THREE.Scene();
    scene.add(new THREE.Mesh(geometry, material));
    scene.add(new THREE.Mesh(geometry, new THREE.MeshBasicMaterial(
        {color: 0x33415c, wireframe: true, transparent: true, opacity: 0.12})));
    scene.add(new THREE.AmbientLight(0xffffff, 0.45));

    // The photo's camera: at the origin of the camera frame (x right, y down, z forward),
    // looking at the mesh; the light comes from the viewer.
    const sphere = geometry.boundingSphere;
    const fov = parseFloat(canvas.dataset.fov) || 50;
    const camera = new THREE.PerspectiveCamera(fov, canvas.width / canvas.height,
        Math.max(sphere.radius * 0.01, 0.1), sphere.center.length() * 4 + sphere.radius * 10);
    camera.up.set(0, -1, 0);
    camera.position.set(0, 0, 0);
    if (sphere.center.length() < sphere.radius) camera.position.set(0, 0, sphere.center.z - 3 * sphere.radius);
    camera.lookAt(sphere.center);
    const light = new THREE.DirectionalLight(0xffffff, 0.7);
    camera.add(light);
    scene.add(camera);

    const controls = new THREE.OrbitControls(camera, canvas);
    controls.target.copy(sphere.center);
    controls.update();
    // Drawn: the time since the navigation started at the first frame (the browser test
    // reads it).
    function render() {
      const r = renderer();
      const size = r.getSize(new THREE.Vector2());
      if (size.x !== canvas.width || size.y !== canvas.height) r.setSize(canvas.width, canvas.height, false);
      r.render(scene, camera);
      view.drawImage(r.domElement, 0, 0);
      if (!canvas.dataset.drawn) canvas.dataset.drawn = String(Math.round(performance.now()));
    }
    controls.addEventListener('change', render);
    render();
  }

  const meshes = window.DEFRECON_MESHES || {};
  document.querySelectorAll('canvas.viewer').forEach(function (canvas) {
    const mesh = meshes[canvas.dataset.mesh];
    if (!mesh) {
      canvas.insertAdjacentHTML('afterend', '<p class="none">The mesh data did not load.</p>');
      return;
    }
    try {
      show(canvas, mesh);
    } catch (e) {
      canvas.insertAdjacentHTML('afterend', '<p class="none">No 3D view: ' + e.message + '</p>');
      throw e;
    }
  });
})();
