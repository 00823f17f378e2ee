//! The simulated down-facing fisheye camera of the MAV (reference §V-D): ray-casts a 2.5-D scene
//! of thin plates, a platform and textured ground into an RGB8 frame with exposure changes,
//! vignetting, specular highlights and sensor noise.
//!
//! Every pixel's camera-frame ray is computed once in [`DownCamera::new`]; a frame rotates them
//! into the world and intersects the ground plane, the platform box and the plates' facets (only
//! for pixels inside each one's projected bounding box). `render` does not allocate.

/// The objects' colour classes, shared with the detector.
pub use hal::camera::ObjectColour;
use hal::camera::{CameraMount, FisheyeIntrinsics, FrameInfo, PixelFormat};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::noise::Gaussian;

/// Shape of a pickable plate (reference Table III: a flat 150 mm plate, a 165 mm plate bent 30°).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A flat square plate.
    FlatPlate {
        /// Side, metres.
        side_m: f64,
        /// Thickness, metres.
        thickness_m: f64,
    },
    /// A square plate bent along its middle (the bend line along the object's local y).
    BentPlate {
        /// Side before bending, metres.
        side_m: f64,
        /// Thickness, metres.
        thickness_m: f64,
        /// Bend angle between the two halves' planes, degrees (each half tilts by half of it).
        bend_deg: f64,
        /// True: ridge up (convex, edges on the surface); false: valley (edges up).
        convex: bool,
    },
}

/// One object of the scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneObject {
    /// Colour class.
    pub colour: ObjectColour,
    /// Shape.
    pub shape: Shape,
    /// ENU: x, y the centre of the top surface's footprint (its CoG), z the height of the surface
    /// it lies on.
    pub centre_m: [f64; 3],
    /// Yaw of the object's local x (across the bend) from ENU x, radians.
    pub yaw_rad: f64,
}

impl SceneObject {
    /// Height of the flat approximation of its top surface (§IV-A): the mean height of the top
    /// facets, metres ENU.
    pub fn top_height_m(&self) -> f64 {
        let (thickness, rise) = self.thickness_and_rise();
        self.centre_m[2] + thickness + rise / 2.0
    }

    /// The four corners of its footprint in ENU x, y.
    pub fn footprint_corners(&self) -> [[f64; 2]; 4] {
        let (a, b) = self.half_extents();
        let (s, c) = self.yaw_rad.sin_cos();
        [[-a, -b], [a, -b], [a, b], [-a, b]].map(|[lx, ly]| {
            [
                self.centre_m[0] + c * lx - s * ly,
                self.centre_m[1] + s * lx + c * ly,
            ]
        })
    }

    /// Half extents of the footprint along local x (across the bend) and y.
    fn half_extents(&self) -> (f64, f64) {
        match self.shape {
            Shape::FlatPlate { side_m, .. } => (side_m / 2.0, side_m / 2.0),
            Shape::BentPlate {
                side_m, bend_deg, ..
            } => (
                (side_m / 2.0) * (bend_deg.to_radians() / 2.0).cos(),
                side_m / 2.0,
            ),
        }
    }

    /// Thickness and the height the bend raises the ridge (convex) or the edges (concave).
    fn thickness_and_rise(&self) -> (f64, f64) {
        match self.shape {
            Shape::FlatPlate { thickness_m, .. } => (thickness_m, 0.0),
            Shape::BentPlate {
                side_m,
                thickness_m,
                bend_deg,
                ..
            } => (
                thickness_m,
                (side_m / 2.0) * (bend_deg.to_radians() / 2.0).sin(),
            ),
        }
    }
}

/// A grey box the object may sit on; it may move (the caller updates `centre_m`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Platform {
    /// ENU: centre of its footprint, z the surface it stands on.
    pub centre_m: [f64; 3],
    /// Size along ENU x and y, metres.
    pub size_m: [f64; 2],
    /// Height of its top above `centre_m[2]`, metres.
    pub height_m: f64,
}

impl Platform {
    /// Height of its top, metres ENU.
    pub fn top_m(&self) -> f64 {
        self.centre_m[2] + self.height_m
    }
}

/// What the camera sees besides the ground.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scene {
    /// Objects.
    pub objects: Vec<SceneObject>,
    /// An optional platform.
    pub platform: Option<Platform>,
}

/// Look of the ground: concrete or dry grass, grey-brown with low-frequency variation and darker
/// patches (clutter for the HSV thresholds, never object-coloured).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundTexture {
    /// Mean colour, RGB 0-255.
    pub base_rgb: [f32; 3],
    /// Relative brightness variation of the low-frequency texture (±).
    pub variation: f32,
    /// Fraction by which a dark patch darkens the ground.
    pub patch_darkening: f32,
    /// Wavelength of the low-frequency texture, metres.
    pub wavelength_m: f32,
}

impl Default for GroundTexture {
    fn default() -> Self {
        // Ours: a value of about 0.45 with saturation 0.2 at hue 35° (dusty concrete); its
        // darkest patch under the dimmest exposure and corner vignetting stays above value 0.19.
        Self {
            base_rgb: [125.0, 112.0, 96.0],
            variation: 0.2,
            patch_darkening: 0.3,
            wavelength_m: 0.6,
        }
    }
}

/// Settings of the simulated camera. All defaults are ours, chosen to look like an indoor
/// motion-capture room with ceiling lights (§V-D).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DownCameraConfig {
    /// Lens and sensor.
    pub intrinsics: FisheyeIntrinsics,
    /// Where the camera sits on the MAV.
    pub mount: CameraMount,
    /// Standard deviation of per-pixel, per-channel noise, digital numbers (0-255).
    pub noise_sigma: f64,
    /// Range of the per-frame exposure gain (auto-exposure hunting), drawn uniformly.
    pub exposure_range: [f64; 2],
    /// Brightness lost at the image corner (falls off with θ²).
    pub vignetting: f64,
    /// Probability that an object is glossy (shows a specular highlight), per object.
    pub specular_probability: f64,
    /// Peak brightness a highlight adds, fraction of full scale.
    pub specular_strength: f64,
    /// Phong exponent of the highlight (larger: smaller spot).
    pub specular_shininess: f64,
    /// The point light (a ceiling lamp), ENU metres; the highlight sits where the plate mirrors
    /// it towards the camera, so it moves with the camera.
    pub light_position_m: [f64; 3],
    /// Ambient share of the diffuse shading.
    pub ambient: f64,
    /// The ground's look.
    pub ground: GroundTexture,
}

impl Default for DownCameraConfig {
    fn default() -> Self {
        Self {
            intrinsics: FisheyeIntrinsics::default(),
            mount: CameraMount::default(),
            noise_sigma: 3.0,
            exposure_range: [0.85, 1.15],
            vignetting: 0.25,
            specular_probability: 0.5,
            specular_strength: 0.5,
            specular_shininess: 1500.0,
            light_position_m: [0.8, 0.5, 3.5],
            ambient: 0.45,
            ground: GroundTexture::default(),
        }
    }
}

/// Albedo of each colour class, RGB 0-255 (ours: painted steel).
fn albedo(colour: ObjectColour) -> [f32; 3] {
    match colour {
        ObjectColour::Red => [185.0, 35.0, 30.0],
        ObjectColour::Blue => [35.0, 70.0, 180.0],
        ObjectColour::Black => [20.0, 20.0, 22.0],
    }
}

const SKY_RGB: [f32; 3] = [205.0, 208.0, 212.0];
const PLATFORM_RGB: [f32; 3] = [150.0, 150.0, 150.0];
/// Noise table size; a per-frame random offset decorrelates frames.
const NOISE_LEN: usize = 1 << 18;
const LATTICE: usize = 64;
/// Texels along a side of the ground tile (a power of two: wrapping is a mask).
const TEXTURE: usize = 2048;

/// A planar facet of a plate, in the world frame for one frame.
#[derive(Debug, Clone, Copy, Default)]
struct Facet {
    point: [f64; 3],
    normal: [f64; 3],
    /// Local-x interval of the footprint the facet covers.
    lx: [f64; 2],
}

/// Per-frame geometry of one object.
#[derive(Debug, Clone, Copy, Default)]
struct Prepared {
    facets: [Facet; 2],
    count: usize,
    centre: [f64; 2],
    cos_sin: [f64; 2],
    half_y: f64,
    albedo: [f32; 3],
    glossy: bool,
    bbox: [usize; 4],
}

/// Objects handled per frame; more are not drawn (a scene is a few plates).
pub const MAX_OBJECTS: usize = 16;

/// The simulated down camera.
pub struct DownCamera {
    config: DownCameraConfig,
    rng: ChaCha8Rng,
    seed: u64,
    rays: Vec<[f32; 3]>,
    vignette: Vec<f32>,
    noise: Vec<i8>,
    /// The ground texture, one tile of TEXTURE² texels repeated over the plane.
    ground: Vec<[u8; 3]>,
    texel_per_m: f64,
    sequence: u32,
}

impl DownCamera {
    /// Precomputes the per-pixel rays and vignetting, the noise table and the ground texture
    /// (about 13 MB; a fraction of a second).
    pub fn new(config: DownCameraConfig, seed: u64) -> Self {
        let k = config.intrinsics;
        let (w, h) = (k.width as usize, k.height as usize);
        let mut rays = Vec::with_capacity(w * h);
        for v in 0..h {
            for u in 0..w {
                rays.push(k.unproject([u as f64, v as f64]).map(|x| x as f32));
            }
        }
        let corner = k.unproject([0.0, 0.0])[2].clamp(-1.0, 1.0).acos().max(1e-6);
        let vignette = rays
            .iter()
            .map(|r| {
                let t = f64::from(r[2]).clamp(-1.0, 1.0).acos() / corner;
                (1.0 - config.vignetting * t * t).max(0.0) as f32
            })
            .collect();
        let mut g = Gaussian::new(seed ^ 0x6e6f_6973_6500);
        let noise = (0..NOISE_LEN)
            .map(|_| {
                (g.sample() * config.noise_sigma)
                    .round()
                    .clamp(-127.0, 127.0) as i8
            })
            .collect();
        let mut lrng = ChaCha8Rng::seed_from_u64(seed ^ 0x6772_6f75_6e64);
        let lattice: Vec<f32> = (0..LATTICE * LATTICE)
            .map(|_| lrng.random::<f32>())
            .collect();
        // The texture spans one period of the lattice (38.4 m at the defaults).
        let texel = config.ground.wavelength_m * LATTICE as f32 / TEXTURE as f32;
        let mut ground = Vec::with_capacity(TEXTURE * TEXTURE);
        for ty in 0..TEXTURE {
            for tx in 0..TEXTURE {
                let rgb = ground_rgb(
                    &config.ground,
                    &lattice,
                    (tx as f32 + 0.5) * texel,
                    (ty as f32 + 0.5) * texel,
                );
                ground.push(rgb.map(|c| c.round().clamp(0.0, 255.0) as u8));
            }
        }
        Self {
            config,
            rng: ChaCha8Rng::seed_from_u64(seed),
            seed,
            rays,
            vignette,
            noise,
            ground,
            texel_per_m: 1.0 / f64::from(texel),
            sequence: 0,
        }
    }

    /// Restarts the camera's per-frame randomness (noise offset, exposure) and the objects' gloss
    /// from `seed`, keeping the rays, the noise table and the ground of the construction seed: a
    /// new episode with the same camera without the set-up's cost.
    pub fn reseed(&mut self, seed: u64) {
        self.seed = seed;
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.sequence = 0;
    }

    /// The configuration in use.
    pub fn config(&self) -> &DownCameraConfig {
        &self.config
    }

    /// True when the scene's object number `index` shows specular highlights (drawn per object
    /// from the seed with `specular_probability`).
    pub fn is_glossy(&self, index: usize) -> bool {
        unit_hash(self.seed, index as u64) < self.config.specular_probability
    }

    /// Bytes of one frame (stride 3·width).
    pub fn frame_len(&self) -> usize {
        3 * self.rays.len()
    }

    /// Renders one RGB8 frame (stride 3·width) seen from the MAV's base at `body_position_m`
    /// (ENU) with attitude `body_attitude_wxyz` (body FLU to world ENU). An `out` shorter than a
    /// frame is left untouched and an empty [`FrameInfo`] returned. Never allocates.
    pub fn render(
        &mut self,
        body_position_m: [f64; 3],
        body_attitude_wxyz: [f64; 4],
        scene: &Scene,
        out: &mut [u8],
    ) -> FrameInfo {
        let k = self.config.intrinsics;
        let (w, h) = (k.width as usize, k.height as usize);
        if out.len() < 3 * w * h {
            return FrameInfo {
                width: 0,
                height: 0,
                stride: 0,
                format: PixelFormat::Rgb8,
                sequence: self.sequence,
            };
        }
        let [qw, qx, qy, qz] = body_attitude_wxyz;
        let w_r_b = UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz))
            .to_rotation_matrix()
            .into_inner();
        let m = &self.config.mount.rotation_body_from_camera;
        let b_r_c = Matrix3::new(
            m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2],
        );
        let w_r_c = w_r_b * b_r_c;
        let cam =
            Vector3::from(body_position_m) + w_r_b * Vector3::from(self.config.mount.offset_body_m);
        let cam = [cam.x, cam.y, cam.z];
        let r = w_r_c;
        let to_camera = |p: [f64; 3]| -> [f64; 3] {
            let d = Vector3::new(p[0] - cam[0], p[1] - cam[1], p[2] - cam[2]);
            let c = w_r_c.transpose() * d;
            [c.x, c.y, c.z]
        };

        let exposure = self
            .rng
            .random_range(self.config.exposure_range[0]..=self.config.exposure_range[1])
            as f32;
        let noise_offset = self.rng.random_range(0..NOISE_LEN);

        // Per-frame geometry: plates' facets and screen boxes, the platform's box.
        let mut prepared = [Prepared::default(); MAX_OBJECTS];
        let n_obj = scene.objects.len().min(MAX_OBJECTS);
        for (i, (o, p)) in scene.objects.iter().zip(prepared.iter_mut()).enumerate() {
            *p = self.prepare(o, i, &to_camera, w, h);
        }
        let light = self.config.light_position_m;
        let ambient = self.config.ambient as f32;
        let platform_box = scene.platform.map(|pl| {
            let (hx, hy) = (pl.size_m[0] / 2.0, pl.size_m[1] / 2.0);
            let lo = [pl.centre_m[0] - hx, pl.centre_m[1] - hy, pl.centre_m[2]];
            let hi = [pl.centre_m[0] + hx, pl.centre_m[1] + hy, pl.top_m()];
            let bbox = screen_box(&k, &to_camera, w, h, |s| {
                let (ax, ay) = (
                    lo[0] + (hi[0] - lo[0]) * s[0],
                    lo[1] + (hi[1] - lo[1]) * s[1],
                );
                [ax, ay, if s[2] > 0.5 { hi[2] } else { lo[2] }]
            });
            // The lamp is metres away: one diffuse term for the whole top.
            let top_shade = diffuse(
                [0.0, 0.0, 1.0],
                [pl.centre_m[0], pl.centre_m[1], hi[2]],
                light,
                ambient,
            );
            (lo, hi, bbox, top_shade)
        });

        // Plain arrays and zipped iterators in the pixel loop: nalgebra's indexing and slice
        // bounds checks are not optimised away at the dev profile's opt-level 1.
        // The ground path in f32 (a ray to 1e-7 rad, the hit to 1e-4 texel); platform and
        // plates, in a few pixels each, in f64.
        let r = [
            [r[(0, 0)] as f32, r[(0, 1)] as f32, r[(0, 2)] as f32],
            [r[(1, 0)] as f32, r[(1, 1)] as f32, r[(1, 2)] as f32],
            [r[(2, 0)] as f32, r[(2, 1)] as f32, r[(2, 2)] as f32],
        ];
        // The camera's position in texels, reduced into the tile and shifted by 16 tiles so the
        // truncating cast below is a floor for any hit within 600 m.
        let tpm = self.texel_per_m as f32;
        let tile = TEXTURE as f64;
        let cam_tx = ((cam[0] * self.texel_per_m).rem_euclid(tile) + 16.0 * tile) as f32;
        let cam_ty = ((cam[1] * self.texel_per_m).rem_euclid(tile) + 16.0 * tile) as f32;
        let cam_z = cam[2] as f32;
        let any_solid = platform_box.is_some() || n_obj > 0;
        let mut noise_at = noise_offset;
        let (mut u, mut v) = (0usize, 0usize);
        let pixels = self
            .rays
            .iter()
            .zip(&self.vignette)
            .zip(out.chunks_exact_mut(3));
        for ((c, &vignette), px) in pixels {
            let df = [
                r[0][0] * c[0] + r[0][1] * c[1] + r[0][2] * c[2],
                r[1][0] * c[0] + r[1][1] * c[1] + r[1][2] * c[2],
                r[2][0] * c[0] + r[2][1] * c[1] + r[2][2] * c[2],
            ];
            let mut best = f64::INFINITY;
            let mut rgb = SKY_RGB;
            if df[2] < 0.0 && cam_z > 0.0 {
                let t = -cam_z / df[2];
                best = f64::from(t);
                let ix = ((cam_tx + t * df[0] * tpm) as usize) & (TEXTURE - 1);
                let iy = ((cam_ty + t * df[1] * tpm) as usize) & (TEXTURE - 1);
                rgb = self.ground[iy * TEXTURE + ix].map(f32::from);
            }
            let d = df.map(f64::from);
            if any_solid
                && let Some((lo, hi, bbox, top_shade)) = platform_box
                && inside(bbox, u, v)
            {
                // The top first: from above it is what a ray meets unless it enters a side.
                let t_top = (hi[2] - cam[2]) / d[2];
                let (x, y) = (cam[0] + t_top * d[0], cam[1] + t_top * d[1]);
                if cam[2] > hi[2]
                    && t_top > 0.0
                    && t_top < best
                    && x >= lo[0]
                    && x <= hi[0]
                    && y >= lo[1]
                    && y <= hi[1]
                {
                    best = t_top;
                    rgb = PLATFORM_RGB.map(|c| c * top_shade);
                } else if let Some((t, normal)) = ray_box(cam, d, lo, hi)
                    && t < best
                {
                    best = t;
                    let hit = [cam[0] + t * d[0], cam[1] + t * d[1], cam[2] + t * d[2]];
                    let s = diffuse(normal, hit, light, ambient);
                    rgb = PLATFORM_RGB.map(|x| x * s);
                }
            }
            for p in &prepared[..n_obj] {
                if !inside(p.bbox, u, v) {
                    continue;
                }
                for f in &p.facets[..p.count] {
                    let denom = dot(f.normal, d);
                    if denom.abs() < 1e-9 {
                        continue;
                    }
                    let t = dot(f.normal, sub(f.point, cam)) / denom;
                    if !(t > 0.0 && t < best) {
                        continue;
                    }
                    let hit = [cam[0] + t * d[0], cam[1] + t * d[1], cam[2] + t * d[2]];
                    let (ex, ey) = (hit[0] - p.centre[0], hit[1] - p.centre[1]);
                    let lx = p.cos_sin[0] * ex + p.cos_sin[1] * ey;
                    let ly = -p.cos_sin[1] * ex + p.cos_sin[0] * ey;
                    if lx < f.lx[0] || lx > f.lx[1] || ly.abs() > p.half_y {
                        continue;
                    }
                    best = t;
                    // The side the camera sees (a thin plate looks alike from both).
                    let n = if denom > 0.0 {
                        f.normal.map(|x| -x)
                    } else {
                        f.normal
                    };
                    let s = diffuse(n, hit, light, ambient);
                    let mut spec = 0.0f32;
                    if p.glossy {
                        let l = normalise(sub(light, hit));
                        let half = normalise([l[0] - d[0], l[1] - d[1], l[2] - d[2]]);
                        let nh = dot(n, half).max(0.0);
                        spec = (self.config.specular_strength
                            * nh.powf(self.config.specular_shininess)
                            * 255.0) as f32;
                    }
                    rgb = p.albedo.map(|x| x * s + spec);
                }
            }
            let gain = exposure * vignette;
            for (ch, out) in px.iter_mut().enumerate() {
                let n = f32::from(self.noise[(noise_at + ch) & (NOISE_LEN - 1)]);
                // Float-to-int casts saturate: no clamp needed.
                *out = (rgb[ch] * gain + n) as u8;
            }
            noise_at += 3;
            u += 1;
            if u == w {
                u = 0;
                v += 1;
            }
        }
        self.sequence = self.sequence.wrapping_add(1);
        FrameInfo {
            width: k.width,
            height: k.height,
            stride: 3 * k.width,
            format: PixelFormat::Rgb8,
            sequence: self.sequence,
        }
    }

    /// Facets, screen box and look of one object for this frame.
    fn prepare(
        &self,
        o: &SceneObject,
        index: usize,
        to_camera: &impl Fn([f64; 3]) -> [f64; 3],
        w: usize,
        h: usize,
    ) -> Prepared {
        let (a, b) = o.half_extents();
        let (thickness, rise) = o.thickness_and_rise();
        let (s, c) = o.yaw_rad.sin_cos();
        let base = o.centre_m[2] + thickness;
        let world = |lx: f64, ly: f64, z: f64| {
            [
                o.centre_m[0] + c * lx - s * ly,
                o.centre_m[1] + s * lx + c * ly,
                z,
            ]
        };
        let mut p = Prepared {
            centre: [o.centre_m[0], o.centre_m[1]],
            cos_sin: [c, s],
            half_y: b,
            albedo: albedo(o.colour),
            glossy: self.is_glossy(index),
            ..Prepared::default()
        };
        // Surface height along local x: z(lx) for the two halves.
        let (z_mid, z_edge) = match o.shape {
            Shape::FlatPlate { .. } => (base, base),
            Shape::BentPlate { convex: true, .. } => (base + rise, base),
            Shape::BentPlate { convex: false, .. } => (base, base + rise),
        };
        let facet = |x_from: f64, x_to: f64, z_from: f64, z_to: f64| {
            // Normal of the plane through the local line (x, z) with slope along x.
            let slope = (z_to - z_from) / (x_to - x_from);
            let nl = [-slope, 0.0, 1.0];
            let n = normalise([c * nl[0] - s * nl[1], s * nl[0] + c * nl[1], nl[2]]);
            Facet {
                point: world(x_from, 0.0, z_from),
                normal: n,
                lx: [x_from.min(x_to), x_from.max(x_to)],
            }
        };
        if matches!(o.shape, Shape::FlatPlate { .. }) {
            p.facets[0] = facet(-a, a, base, base);
            p.count = 1;
        } else {
            p.facets[0] = facet(-a, 0.0, z_edge, z_mid);
            p.facets[1] = facet(0.0, a, z_mid, z_edge);
            p.count = 2;
        }
        let (z_lo, z_hi) = (o.centre_m[2], base + rise);
        p.bbox = screen_box(&self.config.intrinsics, to_camera, w, h, |t| {
            world(
                -a + 2.0 * a * t[0],
                -b + 2.0 * b * t[1],
                if t[2] > 0.5 { z_hi } else { z_lo },
            )
        });
        p
    }
}

/// Pixel box [u0, v0, u1, v1] (inclusive) covering a box-like solid: `point` maps (s, t, top) in
/// [0, 1]² × {0, 1} to the world; its edges are sampled because a fisheye bends straight edges
/// outwards of the corners' hull. The whole image when any sample is behind the camera.
fn screen_box(
    k: &FisheyeIntrinsics,
    to_camera: &impl Fn([f64; 3]) -> [f64; 3],
    w: usize,
    h: usize,
    point: impl Fn([f64; 3]) -> [f64; 3],
) -> [usize; 4] {
    const N: usize = 8;
    let full = [0, 0, w - 1, h - 1];
    let (mut u0, mut v0, mut u1, mut v1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for top in [0.0, 1.0] {
        for i in 0..=N {
            let t = i as f64 / N as f64;
            for st in [[t, 0.0], [t, 1.0], [0.0, t], [1.0, t]] {
                let Some(px) = k.project(to_camera(point([st[0], st[1], top]))) else {
                    return full;
                };
                u0 = u0.min(px[0]);
                v0 = v0.min(px[1]);
                u1 = u1.max(px[0]);
                v1 = v1.max(px[1]);
            }
        }
    }
    // Margin for the bulge between samples.
    let pad = 3.0 + 0.05 * (u1 - u0).max(v1 - v0);
    let clamp = |x: f64, hi: usize| (x.max(0.0) as usize).min(hi);
    if u1 + pad < 0.0 || v1 + pad < 0.0 || u0 - pad > (w - 1) as f64 || v0 - pad > (h - 1) as f64 {
        return [1, 1, 0, 0]; // empty
    }
    [
        clamp(u0 - pad, w - 1),
        clamp(v0 - pad, h - 1),
        clamp(u1 + pad, w - 1),
        clamp(v1 + pad, h - 1),
    ]
}

/// Tileable value noise in [0, 1], bilinear with a smoothstep.
fn value_noise(l: &[f32], x: f32, y: f32) -> f32 {
    let (fx, fy) = (x.floor(), y.floor());
    let (tx, ty) = (x - fx, y - fy);
    let (tx, ty) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
    let (ix, iy) = (
        (fx as i64).rem_euclid(LATTICE as i64) as usize,
        (fy as i64).rem_euclid(LATTICE as i64) as usize,
    );
    let (jx, jy) = ((ix + 1) % LATTICE, (iy + 1) % LATTICE);
    let a = l[iy * LATTICE + ix] + (l[iy * LATTICE + jx] - l[iy * LATTICE + ix]) * tx;
    let b = l[jy * LATTICE + ix] + (l[jy * LATTICE + jx] - l[jy * LATTICE + ix]) * tx;
    a + (b - a) * ty
}

fn ground_rgb(gt: &GroundTexture, l: &[f32], x: f32, y: f32) -> [f32; 3] {
    let (x, y) = (x / gt.wavelength_m, y / gt.wavelength_m);
    let low = value_noise(l, x, y);
    // Every octave has a whole number of periods in the lattice, so the tile repeats without a
    // seam: a second octave at four times the frequency, and the patches on the transposed,
    // offset lattice (uncorrelated with the first).
    let mid = value_noise(l, 4.0 * x + 17.0, 4.0 * y + 5.0);
    let patch_n = value_noise(l, y + 31.0, x + 11.0);
    let patch = ((patch_n - 0.6) * 10.0).clamp(0.0, 1.0);
    let gain = (1.0 + gt.variation * (1.2 * (low - 0.5) + 0.8 * (mid - 0.5)))
        * (1.0 - gt.patch_darkening * patch);
    // Patches are slightly greener (moss, wet concrete) without becoming saturated.
    [
        gt.base_rgb[0] * gain * (1.0 - 0.04 * patch),
        gt.base_rgb[1] * gain,
        gt.base_rgb[2] * gain * (1.0 - 0.06 * patch),
    ]
}

fn inside(b: [usize; 4], u: usize, v: usize) -> bool {
    u >= b[0] && u <= b[2] && v >= b[1] && v <= b[3]
}

/// Entry distance and face normal of a ray into an axis-aligned box (slab method).
fn ray_box(o: [f64; 3], d: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> Option<(f64, [f64; 3])> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    let mut normal = [0.0; 3];
    for a in 0..3 {
        if d[a].abs() < 1e-12 {
            if o[a] < lo[a] || o[a] > hi[a] {
                return None;
            }
            continue;
        }
        let (mut near, mut far) = ((lo[a] - o[a]) / d[a], (hi[a] - o[a]) / d[a]);
        let mut sign = -1.0;
        if near > far {
            core::mem::swap(&mut near, &mut far);
            sign = 1.0;
        }
        if near > t0 {
            t0 = near;
            normal = [0.0; 3];
            normal[a] = sign;
        }
        t1 = t1.min(far);
        if t0 > t1 {
            return None;
        }
    }
    // Camera inside the box: no face to draw.
    (t0 > 0.0).then_some((t0, normal))
}

fn diffuse(n: [f64; 3], hit: [f64; 3], light: [f64; 3], ambient: f32) -> f32 {
    let l = normalise(sub(light, hit));
    ambient + (1.0 - ambient) * (dot(n, l).max(0.0) as f32)
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn normalise(a: [f64; 3]) -> [f64; 3] {
    let n = dot(a, a).sqrt();
    if n > 0.0 { a.map(|x| x / n) } else { a }
}

/// A uniform number in [0, 1) from a seed and an index (splitmix64), so an object's gloss is
/// fixed for the camera's lifetime.
fn unit_hash(seed: u64, index: u64) -> f64 {
    let mut z = seed ^ index.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn level() -> [f64; 4] {
        [1.0, 0.0, 0.0, 0.0]
    }

    fn plate(colour: ObjectColour, at: [f64; 3]) -> SceneObject {
        SceneObject {
            colour,
            shape: Shape::FlatPlate {
                side_m: 0.15,
                thickness_m: 0.004,
            },
            centre_m: at,
            yaw_rad: 0.3,
        }
    }

    fn pixel(frame: &[u8], w: usize, px: [f64; 2]) -> [u8; 3] {
        let o = 3 * (px[1].round() as usize * w + px[0].round() as usize);
        [frame[o], frame[o + 1], frame[o + 2]]
    }

    #[test]
    fn a_plate_appears_where_the_intrinsics_project_it() {
        let cfg = DownCameraConfig {
            specular_probability: 0.0,
            ..DownCameraConfig::default()
        };
        let mut cam = DownCamera::new(cfg, 1);
        let obj = plate(ObjectColour::Blue, [0.3, 0.2, 0.0]);
        let scene = Scene {
            objects: vec![obj],
            platform: None,
        };
        let mut frame = vec![0u8; cam.frame_len()];
        let pos = [0.1, 0.1, 1.0];
        let info = cam.render(pos, level(), &scene, &mut frame);
        assert_eq!((info.width, info.height, info.stride), (640, 480, 1920));
        // The plate's top centre, seen through the mount and the intrinsics.
        let cam_pos = [pos[0] + 0.06, pos[1], pos[2] - 0.04];
        let rel = [
            obj.centre_m[0] - cam_pos[0],
            obj.centre_m[1] - cam_pos[1],
            obj.top_height_m() - cam_pos[2],
        ];
        let c = cfg.mount.to_camera(rel);
        let px = cfg.intrinsics.project(c).expect("in front");
        let rgb = pixel(&frame, 640, px);
        assert!(
            rgb[2] > 100 && rgb[0] < 80,
            "plate centre at {px:?} is {rgb:?}"
        );
        // 20 cm beside it is ground: grey-brown, red above blue.
        let g = cfg
            .intrinsics
            .project(cfg.mount.to_camera([rel[0] + 0.2, rel[1], rel[2]]))
            .expect("in front");
        let rgb = pixel(&frame, 640, g);
        assert!(rgb[0] > rgb[2] && rgb[0] > 50, "ground at {g:?} is {rgb:?}");
    }

    #[test]
    fn the_platform_lifts_and_hides_what_is_under_it() {
        let cfg = DownCameraConfig {
            noise_sigma: 0.0,
            ..DownCameraConfig::default()
        };
        let mut cam = DownCamera::new(cfg, 2);
        let pl = Platform {
            centre_m: [0.0, 0.0, 0.0],
            size_m: [0.6, 0.6],
            height_m: 0.3,
        };
        let scene = Scene {
            objects: vec![],
            platform: Some(pl),
        };
        let mut frame = vec![0u8; cam.frame_len()];
        cam.render([-0.06, 0.0, 1.2], level(), &scene, &mut frame);
        let rgb = pixel(&frame, 640, [319.5, 239.5]);
        assert!(
            rgb[0] == rgb[1] && rgb[1] == rgb[2] && rgb[0] > 90,
            "platform top is grey: {rgb:?}"
        );
    }

    #[test]
    fn a_bent_plate_ridge_is_higher_than_its_edges() {
        let o = SceneObject {
            colour: ObjectColour::Red,
            shape: Shape::BentPlate {
                side_m: 0.165,
                thickness_m: 0.002,
                bend_deg: 30.0,
                convex: true,
            },
            centre_m: [0.0, 0.0, 0.1],
            yaw_rad: 0.0,
        };
        let rise = 0.0825 * 15f64.to_radians().sin();
        assert!((o.top_height_m() - (0.102 + rise / 2.0)).abs() < 1e-12);
        let xs = o.footprint_corners().map(|c| c[0]);
        assert!((xs[1] - 0.0825 * 15f64.to_radians().cos()).abs() < 1e-12);
        // Rendered from straight above, the ridge (local x = 0) faces the light squarely and the
        // halves both show red.
        let cfg = DownCameraConfig {
            noise_sigma: 0.0,
            specular_probability: 0.0,
            ..DownCameraConfig::default()
        };
        let mut cam = DownCamera::new(cfg, 3);
        let mut frame = vec![0u8; cam.frame_len()];
        cam.render(
            [-0.06, 0.0, 1.0],
            level(),
            &Scene {
                objects: vec![o],
                platform: None,
            },
            &mut frame,
        );
        for x in [-0.05, 0.05] {
            let c = cfg.mount.to_camera([x, 0.0, 0.12 - 0.96]);
            let px = cfg.intrinsics.project(c).expect("in front");
            let rgb = pixel(&frame, 640, px);
            assert!(rgb[0] > 100 && rgb[1] < 60, "half at {x} is {rgb:?}");
        }
    }

    #[test]
    fn frames_differ_by_noise_only_and_short_buffers_are_refused() {
        let mut cam = DownCamera::new(
            DownCameraConfig {
                exposure_range: [1.0, 1.0],
                ..Default::default()
            },
            4,
        );
        let scene = Scene::default();
        let (mut a, mut b) = (vec![0u8; cam.frame_len()], vec![0u8; cam.frame_len()]);
        cam.render([0.0, 0.0, 1.0], level(), &scene, &mut a);
        cam.render([0.0, 0.0, 1.0], level(), &scene, &mut b);
        let diff: Vec<f64> = a
            .iter()
            .zip(&b)
            .map(|(x, y)| f64::from(*x) - f64::from(*y))
            .collect();
        let var = diff.iter().map(|d| d * d).sum::<f64>() / diff.len() as f64;
        // The difference of two frames has twice the noise variance: 2·3² = 18.
        assert!((var - 18.0).abs() < 3.0, "frame difference variance {var}");
        let mut short = vec![0u8; 100];
        assert!(
            cam.render([0.0, 0.0, 1.0], level(), &scene, &mut short)
                .is_empty()
        );
    }

    #[test]
    fn looking_at_the_horizon_shows_sky() {
        let cfg = DownCameraConfig {
            noise_sigma: 0.0,
            exposure_range: [1.0, 1.0],
            vignetting: 0.0,
            ..Default::default()
        };
        let mut cam = DownCamera::new(cfg, 5);
        let mut frame = vec![0u8; cam.frame_len()];
        // Pitched 90° nose up: the camera looks forward along the horizon; the image top is sky.
        let s = std::f64::consts::FRAC_1_SQRT_2;
        cam.render(
            [0.0, 0.0, 1.0],
            [s, 0.0, -s, 0.0],
            &Scene::default(),
            &mut frame,
        );
        assert_eq!(pixel(&frame, 640, [320.0, 5.0]), [205, 208, 212]);
    }
}
