// The EGG viewer: draws the scene that egg/view/scene.py built (metres, z up). No network:
// three.js and OrbitControls come from the page's import map (data: URLs written by egg view).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { Line2 } from 'three/addons/lines/Line2.js';
import { LineGeometry } from 'three/addons/lines/LineGeometry.js';
import { LineMaterial } from 'three/addons/lines/LineMaterial.js';

const data = JSON.parse(document.getElementById('egg-scene').textContent);
const host = document.getElementById('view');
const renderer = new THREE.WebGLRenderer({ antialias: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
renderer.setClearColor(0xf4f5f7, 1);
host.appendChild(renderer.domElement);

const scene = new THREE.Scene();
scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.2);
sun.position.set(1, -1, 2);
scene.add(sun);
const camera = new THREE.PerspectiveCamera(40, 1, 0.001, 1000);
camera.up.set(0, 0, 1);
const controls = new OrbitControls(camera, renderer.domElement);
controls.touches = { ONE: THREE.TOUCH.ROTATE, TWO: THREE.TOUCH.DOLLY_PAN };

const lo = new THREE.Vector3(...data.bounds.min), hi = new THREE.Vector3(...data.bounds.max);
const span = Math.max(hi.clone().sub(lo).length(), 1e-3);
const raycaster = new THREE.Raycaster();
const pickables = [];
const groups = {};
const labels = [];

// -- building the layers ---------------------------------------------------------------------
const vec = (p) => new THREE.Vector3(p[0], p[1], p[2]);
const RAMP = ['#440154', '#3b528b', '#21918c', '#5ec962', '#fde725'];  // viridis, 5 stops
function ramp(t) {
  t = Math.min(1, Math.max(0, t)) * (RAMP.length - 1);
  const i = Math.min(RAMP.length - 2, Math.floor(t));
  return new THREE.Color(RAMP[i]).lerp(new THREE.Color(RAMP[i + 1]), t - i);
}
function pickable(object, item, layer) {
  object.userData = { id: item.id, info: item.info || {}, layer };
  pickables.push(object);
  return object;
}
// a polyline `width` CSS pixels wide (three's Line2: WebGL draws no wider plain lines)
const lineMaterials = [];
function polyline(points, colour, values, scale, width = 2) {
  const g = new LineGeometry();
  g.setPositions(points);
  if (values) {
    const c = [];
    for (const v of values) { const col = ramp((v ?? 0) / scale); c.push(col.r, col.g, col.b); }
    g.setColors(c);
  }
  const material = new LineMaterial({ color: values ? 0xffffff : colour, linewidth: width, vertexColors: !!values });
  lineMaterials.push(material);
  const line = new Line2(g, material);
  line.computeLineDistances();
  return line;
}
const sphereCache = {};
function sphere(radius, colour) {
  const key = radius.toFixed(6);
  sphereCache[key] ??= new THREE.SphereGeometry(radius, 14, 10);
  return new THREE.Mesh(sphereCache[key], new THREE.MeshBasicMaterial({ color: colour }));
}

const builders = {
  mesh(layer, group, key) {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(layer.positions, 3));
    g.setIndex(layer.indices);
    g.computeVertexNormals();
    const m = new THREE.Mesh(g, new THREE.MeshLambertMaterial({ color: layer.colour, side: THREE.DoubleSide,
      transparent: true, opacity: 0.55, depthWrite: false }));
    m.renderOrder = -1;
    group.add(pickable(m, { id: layer.label, info: layer.info }, key));
  },
  grid(layer, group, key) {
    const scale = layer.scale_mm ? layer.scale_mm[1] : 1;
    for (const line of layer.lines) group.add(pickable(polyline(line.points, line.colour, line.values, scale, layer.width), line, key));
    for (const node of layer.nodes) {
      const colour = node.value != null ? ramp(node.value / scale) : layer.node_colour;
      const s = sphere(layer.radius, colour);
      s.position.copy(vec(node.point));
      group.add(pickable(s, node, key));
      if (node.label) labels.push({ key, text: node.label, at: vec(node.point) });
    }
  },
  supports(layer, group, key) {
    for (const item of layer.items) {
      const s = sphere(layer.radius, layer.colour);
      s.position.copy(vec(item.point));
      group.add(pickable(s, item, key));
      const q = item.square;
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.Float32BufferAttribute(q, 3));
      g.setIndex([0, 1, 2, 0, 2, 3]);
      group.add(pickable(new THREE.Mesh(g, new THREE.MeshBasicMaterial({ color: layer.colour, side: THREE.DoubleSide,
        transparent: true, opacity: 0.35, depthWrite: false })), item, key));
      group.add(polyline([...q, q[0], q[1], q[2]], layer.colour, null, 1, 1.5));
    }
  },
  outlines(layer, group, key) {
    for (const o of layer.outlines) group.add(pickable(polyline(o.points.flat(), o.colour, null, 1, 1.5), o, key));
  },
  report(layer, group, key) {
    for (const item of layer.items) {
      const s = sphere(layer.radius, item.colour);
      s.position.copy(vec(item.point));
      group.add(pickable(s, item, key));
      if (item.measured) group.add(polyline([...item.target, ...item.measured], '#777777', null, 1, 1.5));
      if (item.push && item.measured) {
        const d = vec(item.push), len = d.length() * layer.arrow_scale;
        const arrow = new THREE.ArrowHelper(d.normalize(), vec(item.measured), len, item.colour, 0.3 * len, 0.15 * len);
        group.add(arrow);
      }
    }
  },
};

const layerBox = document.getElementById('layers');
for (const [key, layer] of Object.entries(data.layers)) {
  const group = new THREE.Group();
  group.name = key;
  builders[layer.kind](layer, group, key);
  scene.add(group);
  groups[key] = group;
  const label = document.createElement('label');
  label.innerHTML = `<input type="checkbox" checked data-layer="${key}"> `;
  label.appendChild(document.createTextNode(layer.label));
  label.firstChild.addEventListener('change', (e) => setLayer(key, e.target.checked));
  layerBox.appendChild(label);
}
for (const [key, why] of Object.entries(data.missing || {})) {
  const label = document.createElement('label');
  label.className = 'missing';
  label.innerHTML = `<input type="checkbox" disabled data-missing="${key}"> `;
  label.appendChild(document.createTextNode(why));
  layerBox.appendChild(label);
}
document.getElementById('notes').textContent = (data.notes || []).join('; ');

// -- legend ----------------------------------------------------------------------------------
const legend = document.getElementById('legend');
function drawLegend() {
  const parts = [];
  if (groups.members && groups.members.visible) {
    parts.push('<div>lamellas:' + (data.family_colours || []).map((c, i) =>
      `<span class="sw" style="background:${c}"></span>family ${i}`).join('') + '</div>');
  }
  const sim = data.layers.sim;
  if (sim && groups.sim.visible) {
    const [a, b] = sim.scale_mm;
    parts.push(`<div>simulated: distance to design surface (mm)</div>
      <div class="ramp" style="background:linear-gradient(to right,${RAMP.join(',')})"></div>
      <div class="ticks"><span>${a}</span><span>${(b / 2).toFixed(2)}</span><span>${b.toFixed(2)}</span></div>`);
  }
  const rep = data.layers.report;
  if (rep && groups.report.visible) {
    parts.push('<div>verdicts:' + Object.entries(rep.verdict_colours).map(([v, c]) =>
      `<span class="sw" style="background:${c}"></span>${v}`).join('') +
      `</div><div>push arrows drawn ${rep.arrow_scale}x their length</div>`);
  }
  legend.innerHTML = parts.join('');
  legend.style.display = parts.length ? 'block' : 'none';
}

// -- camera, rendering and labels --------------------------------------------------------------
function resize() {
  const w = host.clientWidth, h = host.clientHeight;
  renderer.setSize(w, h);
  for (const m of lineMaterials) m.resolution.set(w, h);
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
  render();
}
// frame the visible layers, or (patchOnly) the design patch on the surface
function fit(patchOnly = false) {
  const box = new THREE.Box3();
  if (patchOnly === true) box.set(vec(data.patch.min), vec(data.patch.max));
  else for (const g of Object.values(groups)) if (g.visible) box.expandByObject(g);
  if (box.isEmpty()) box.set(lo, hi);
  const centre = box.getCenter(new THREE.Vector3()), radius = box.getSize(new THREE.Vector3()).length() / 2;
  const fov = THREE.MathUtils.degToRad(camera.fov), hfov = 2 * Math.atan(Math.tan(fov / 2) * camera.aspect);
  const dist = 1.1 * radius / Math.sin(Math.min(fov, hfov) / 2);
  camera.position.copy(centre).add(new THREE.Vector3(0.35, -1, 0.8).normalize().multiplyScalar(dist));
  camera.near = dist / 1000; camera.far = dist * 10;
  camera.updateProjectionMatrix();
  controls.target.copy(centre);
  controls.update();
  render();
}
const labelBox = document.getElementById('labels'), idsBox = document.getElementById('ids');
function drawLabels() {
  const w = host.clientWidth, h = host.clientHeight, out = [], placed = [];
  if (idsBox.checked) {
    for (const l of labels) {
      if (!groups[l.key].visible) continue;
      const p = l.at.clone().project(camera);
      if (p.z > 1 || Math.abs(p.x) > 1 || Math.abs(p.y) > 1) continue;
      const x = (p.x + 1) / 2 * w, y = (1 - p.y) / 2 * h;
      // a label that would overlap one already placed is left out (zoom in to see it)
      if (placed.some(([a, b]) => Math.abs(a - x) < 22 && Math.abs(b - y) < 12)) continue;
      placed.push([x, y]);
      out.push(`<div style="left:${x.toFixed(1)}px;top:${y.toFixed(1)}px">${l.text}</div>`);
    }
  }
  labelBox.innerHTML = out.join('');
}
function render() {
  renderer.render(scene, camera);
  drawLabels();
}
function setLayer(key, on) {
  groups[key].visible = on;
  const box = layerBox.querySelector(`input[data-layer="${key}"]`);
  if (box) box.checked = on;
  drawLegend();
  render();
}

// -- picking ---------------------------------------------------------------------------------
const infoBox = document.getElementById('info');
let selected = null;
// the object under CSS pixel (x, y); a line counts within `slack` pixels (more for a finger)
function pickAt(x, y, slack = 4) {
  const rect = renderer.domElement.getBoundingClientRect();
  const ndc = new THREE.Vector2((x - rect.left) / rect.width * 2 - 1, -((y - rect.top) / rect.height) * 2 + 1);
  const metresPerPixel = 2 * camera.position.distanceTo(controls.target)
    * Math.tan(THREE.MathUtils.degToRad(camera.fov) / 2) / Math.max(rect.height, 1);
  raycaster.params.Line.threshold = slack * metresPerPixel;
  raycaster.params.Line2 = { threshold: 2 * slack };  // pixels, added to the line's width
  raycaster.setFromCamera(ndc, camera);
  const hits = raycaster.intersectObjects(pickables.filter((o) => o.parent.visible), false);
  // a node (a sphere) wins over a line or a surface behind or around it
  hits.sort((a, b) => (b.object.geometry.type === 'SphereGeometry') - (a.object.geometry.type === 'SphereGeometry')
    || a.distance - b.distance);
  return hits.length ? hits[0].object : null;
}
function show(object) {
  selected = object ? object.userData : null;
  if (!object) { infoBox.style.display = 'none'; return; }
  document.getElementById('info-title').textContent = object.userData.id;
  const table = document.getElementById('info-table');
  table.innerHTML = '';
  for (const [k, v] of Object.entries(object.userData.info)) {
    const row = table.insertRow();
    row.insertCell().textContent = k;
    row.insertCell().textContent = v == null ? '–' : String(v);
  }
  infoBox.style.display = 'block';
}
let down = null;
renderer.domElement.addEventListener('pointerdown', (e) => { down = [e.clientX, e.clientY]; });
renderer.domElement.addEventListener('pointerup', (e) => {
  if (down && Math.hypot(e.clientX - down[0], e.clientY - down[1]) < 8) {
    show(pickAt(e.clientX, e.clientY, e.pointerType === 'touch' ? 12 : 4));
  }
  down = null;
});

controls.addEventListener('change', render);
window.addEventListener('resize', resize);
idsBox.addEventListener('change', render);
document.getElementById('fit').addEventListener('click', () => fit(false));
document.getElementById('fit-patch').addEventListener('click', () => fit(true));
document.getElementById('hide').addEventListener('click', () => {
  const p = document.getElementById('panel');
  p.classList.toggle('collapsed');
  document.getElementById('hide').textContent = p.classList.contains('collapsed') ? 'Show panel' : 'Hide panel';
});
// the hide button must stay reachable when the panel body is collapsed
document.getElementById('panel').appendChild(document.getElementById('hide'));

resize();
fit(true);
drawLegend();

// -- what tests and scripts may use: the layers, the camera's projection and the selection -----
window.eggView = {
  ready: true,
  THREE,
  scene: data,
  camera,
  missing: () => Object.keys(data.missing || {}),
  layers: () => Object.fromEntries(Object.entries(groups).map(([k, g]) => [k, { visible: g.visible, objects: g.children.length }])),
  setLayer,
  fit,
  // CSS pixel (x, y) in the viewport of a point (metres), and its depth in [-1, 1]
  project(p) {
    const v = vec(p).project(camera), rect = renderer.domElement.getBoundingClientRect();
    return [rect.left + (v.x + 1) / 2 * rect.width, rect.top + (1 - v.y) / 2 * rect.height, v.z];
  },
  matrices: () => ({ projection: camera.projectionMatrix.elements.slice(), view: camera.matrixWorldInverse.elements.slice(),
    width: renderer.domElement.clientWidth, height: renderer.domElement.clientHeight }),
  selected: () => selected && { id: selected.id, info: selected.info },
  controlsState: () => ({ position: camera.position.toArray(), target: controls.target.toArray() }),
};
