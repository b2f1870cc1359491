// The parts of three.js the report's 3D view uses, as one global (window.TSPH_THREE).
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";

window.TSPH_THREE = { THREE, GLTFLoader, OrbitControls };
