// The 3D view: the glTF scene embedded in the page (water surface, terrain, buildings of the last
// snapshot), lit, framed from the south-east and turned with the mouse (three.js OrbitControls);
// drawn only when the view changes. A checkbox per part shows or hides it.
(function () {
  "use strict";
  const host = document.getElementById("scene-view");
  const status = document.getElementById("scene-status");
  const parts = document.getElementById("scene-parts");
  function fail(text) {
    status.textContent = text;
    status.hidden = false;
    host.hidden = true;
    parts.hidden = true;
  }
  const probe = document.createElement("canvas");
  if (!(probe.getContext("webgl2") || probe.getContext("webgl"))) {
    fail("The 3D view needs WebGL, which this browser does not provide.");
    return;
  }
  const { THREE, GLTFLoader, OrbitControls } = window.TSPH_THREE;
  const binary = atob(document.getElementById("scene-data").textContent.trim());
  const bytes = new Uint8Array(binary.length);
  for (let i = 0; i < binary.length; i++) bytes[i] = binary.charCodeAt(i);

  const renderer = new THREE.WebGLRenderer({ antialias: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  host.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xdfe8f0);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8a7f70, 1.5));
  const sun = new THREE.DirectionalLight(0xffffff, 2.0);
  scene.add(sun, sun.target);
  const camera = new THREE.PerspectiveCamera(45, 1, 0.1, 1000);
  const controls = new OrbitControls(camera, renderer.domElement);
  const draw = () => renderer.render(scene, camera);
  controls.addEventListener("change", draw);
  function resize() {
    const w = host.clientWidth, h = host.clientHeight;
    renderer.setSize(w, h);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
    draw();
  }

  function addToggle(mesh) {
    const label = document.createElement("label");
    const box = document.createElement("input");
    box.type = "checkbox";
    box.checked = true;
    box.addEventListener("change", () => { mesh.visible = box.checked; draw(); });
    label.append(box, " " + (mesh.name || "part"));
    parts.appendChild(label);
  }

  new GLTFLoader().parse(bytes.buffer, "", (gltf) => {
    scene.add(gltf.scene);
    // glTF is y-up (the render stage turns the z-up model): north is -z, east +x.
    const box = new THREE.Box3().setFromObject(gltf.scene);
    const centre = box.getCenter(new THREE.Vector3());
    const radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 1e-3);
    const fromSouthEast = new THREE.Vector3(0.6, 0.8, 1.0).normalize();
    camera.position.copy(centre).addScaledVector(fromSouthEast, 1.7 * radius);
    camera.near = radius / 200;
    camera.far = radius * 50;
    controls.target.copy(centre);
    controls.update();
    sun.position.copy(centre).add(new THREE.Vector3(radius, 2 * radius, 0.5 * radius));
    sun.target.position.copy(centre);
    gltf.scene.traverse((node) => { if (node.isMesh) addToggle(node); });
    new ResizeObserver(resize).observe(host);
    resize();
    host.dataset.loaded = "true";
  }, (error) => fail("The 3D scene could not be read: " + (error && error.message)));
})();
