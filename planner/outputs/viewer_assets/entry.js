// The parts of three.js the plan viewer uses, as one global (window.GRASPLESS_THREE).
export {
  AmbientLight, ArrowHelper, BoxGeometry, BufferAttribute, BufferGeometry, CanvasTexture, Color, CylinderGeometry,
  DirectionalLight, DoubleSide, EdgesGeometry, Group, LineBasicMaterial, LineSegments, Matrix4, Mesh,
  MeshBasicMaterial, MeshStandardMaterial, PerspectiveCamera, PlaneGeometry, Quaternion, Scene, SphereGeometry,
  Sprite, SpriteMaterial, Vector3, WebGLRenderer, GridHelper
} from "three";
export { OrbitControls } from "three/addons/controls/OrbitControls.js";
