//! Analytic tests of the fixed-point shadow rasterizer (thesis §3.2.1, Eq. 3.3).

use glam::{Vec2, Vec3};
use rand::{Rng, SeedableRng, rngs::StdRng};
use shadow_raster::raster::{
    ActorMesh, RasterError, Rasterizer, ShadowImage, rasterize_actors, rasterize_actors_serial,
};
use shadow_raster::reduce::coverage_counts_cpu;
use shadow_raster::stage::{Screen, Stage};

/// Pixels with any of `mask`'s bits set.
fn count(img: &ShadowImage, mask: u32) -> usize {
    img.bits.iter().filter(|&&b| b & mask != 0).count()
}

/// Mean pixel centre of the pixels with `mask`'s bits set.
fn centroid(img: &ShadowImage, mask: u32) -> Vec2 {
    let (mut sum, mut n) = (glam::DVec2::ZERO, 0.0);
    for (k, &b) in img.bits.iter().enumerate() {
        if b & mask != 0 {
            let (x, y) = (k % img.width as usize, k / img.width as usize);
            sum += glam::DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
            n += 1.0;
        }
    }
    (sum / n).as_vec2()
}

/// A square of side `side` in the plane `z = center.z`, rotated by `angle` radians in-plane.
fn plate(center: Vec3, side: f32, angle: f32) -> (Vec<Vec3>, Vec<u32>) {
    let (s, c) = angle.sin_cos();
    let h = side / 2.0;
    let positions = [(-h, -h), (h, -h), (h, h), (-h, h)]
        .iter()
        .map(|&(x, y)| center + Vec3::new(c * x - s * y, s * x + c * y, 0.0))
        .collect();
    (positions, vec![0, 1, 2, 0, 2, 3])
}

/// UV sphere with `slices` longitudes and `stacks` latitude bands, poles along y.
fn uv_sphere(center: Vec3, radius: f32, slices: u32, stacks: u32) -> (Vec<Vec3>, Vec<u32>) {
    let mut positions = Vec::new();
    for i in 0..=stacks {
        let phi = std::f32::consts::PI * i as f32 / stacks as f32;
        for j in 0..slices {
            let theta = std::f32::consts::TAU * j as f32 / slices as f32;
            let dir = Vec3::new(phi.sin() * theta.cos(), phi.cos(), phi.sin() * theta.sin());
            positions.push(center + dir * radius);
        }
    }
    let mut indices = Vec::new();
    for i in 0..stacks {
        for j in 0..slices {
            let a = i * slices + j;
            let b = i * slices + (j + 1) % slices;
            let (c, d) = (a + slices, b + slices);
            indices.extend_from_slice(&[a, b, d, a, d, c]);
        }
    }
    (positions, indices)
}

/// 64×64 pixels of 1 m on the plane z = 0, the light at (0, 0, 2): a point at z = 1 lands at
/// pixel `(2x + 32, 32 − 2y)` with exact dyadic arithmetic.
fn exact_stage() -> Stage {
    Stage {
        light: Vec3::new(0.0, 0.0, 2.0),
        screen: Screen {
            normal: Vec3::Z,
            offset: 0.0,
            center: Vec3::ZERO,
            up: Vec3::Y,
            width: 16.0,
            height: 16.0,
            resolution: [64, 64],
        },
        floor_height: -100.0,
        props: Vec::new(),
        floor_region: None,
    }
}

/// The world point (z = 1) of [`exact_stage`] that projects onto pixel position `(x, y)`.
fn at_pixel(x: f32, y: f32) -> Vec3 {
    Vec3::new((x - 32.0) / 8.0, (32.0 - y) / 8.0, 1.0)
}

fn render(stage: &Stage, actors: &[ActorMesh<'_>]) -> ShadowImage {
    let mut img = ShadowImage::default();
    rasterize_actors(stage, actors, &mut img).unwrap();
    img
}

#[test]
fn square_plate_shadow_has_the_magnified_area_and_centre() {
    let stage = Stage::default();
    let pixel = stage.pixel_size();
    let screen_distance = stage.light.z - stage.screen.offset;
    let side = 0.5;
    for (z, angle) in [
        (3.0, 0.0),
        (2.0, 0.0),
        (2.0, std::f32::consts::FRAC_PI_6),
        (4.5, 1.1),
    ] {
        let center = Vec3::new(0.13, 1.41, z);
        let (positions, indices) = plate(center, side, angle);
        let img = render(
            &stage,
            &[ActorMesh {
                positions: &positions,
                indices: &indices,
            }],
        );
        let m = screen_distance / (stage.light.z - z);
        let side_px = side * m / pixel.x;
        let expected = side_px * side_px;
        let n = count(&img, 1) as f32;
        eprintln!("plate z {z} angle {angle}: {n} px vs {expected}");
        assert!(
            (n - expected).abs() <= 4.0 * side_px,
            "z {z} angle {angle}: {n} pixels, expected {expected}"
        );
        let c = centroid(&img, 1);
        let projected = stage.project(center).unwrap();
        assert!(
            c.distance(projected) < 0.5,
            "z {z}: centroid {c}, projected centre {projected}"
        );
        if z == 3.0 && angle == 0.0 {
            // m = 2: a 64 px square whose edges lie ≥ 0.1 px from pixel centres covers
            // exactly 64 × 64 centres.
            assert_eq!(n, 4096.0);
        }
    }
}

/// Area (in m²) and centre offset along the tilt (m) of the section of the tangent cone from
/// `light` to the sphere `(center, radius)` by the screen plane of `stage`.
///
/// With axis tilt θ from the plane normal, half-angle α = asin(R/d), apex height h and
/// A = cos²α − sin²θ, the section is an ellipse of semi-axes h·cosα·sinα/A (along the tilt)
/// and h·sinα/√A, centred h·sinθ·cosθ/A from the light's foot.
fn cone_section(stage: &Stage, center: Vec3, radius: f32) -> (f64, f64, Vec3) {
    let n = stage.screen.normal.as_dvec3();
    let l = stage.light.as_dvec3();
    let axis = center.as_dvec3() - l;
    let d = axis.length();
    let h = n.dot(l) - f64::from(stage.screen.offset);
    let cos_theta = -axis.dot(n) / d;
    let sin2_theta = 1.0 - cos_theta * cos_theta;
    let sin_alpha = f64::from(radius) / d;
    let cos_alpha = (1.0 - sin_alpha * sin_alpha).sqrt();
    let a = cos_alpha * cos_alpha - sin2_theta;
    let area = std::f64::consts::PI * h * h * cos_alpha * sin_alpha * sin_alpha / a.powf(1.5);
    let offset = h * sin2_theta.sqrt() * cos_theta / a;
    let tilt = axis + n * axis.dot(-n);
    let dir = if tilt.length() > 1e-12 {
        tilt.normalize()
    } else {
        glam::DVec3::ZERO
    };
    (area, offset, dir.as_vec3())
}

/// Checks the shadow of a UV sphere against [`cone_section`]: area within 2 %, centroid
/// within 1 px of the ellipse centre. Returns (pixels, expected pixels).
fn check_sphere(stage: &Stage, center: Vec3, radius: f32) -> (f64, f64) {
    let pixel = stage.pixel_size();
    let pixel_area = f64::from(pixel.x * pixel.y);
    let (right, up) = stage.screen_axes();
    let foot = stage.project(stage.light - stage.screen.normal).unwrap();
    let (positions, indices) = uv_sphere(center, radius, 64, 32);
    let img = render(
        stage,
        &[ActorMesh {
            positions: &positions,
            indices: &indices,
        }],
    );
    let (area, offset, dir) = cone_section(stage, center, radius);
    let expected = area / pixel_area;
    let n = count(&img, 1) as f64;
    assert!(
        (n / expected - 1.0).abs() < 0.02,
        "sphere at {center}: {n} pixels, cone section {expected}"
    );
    let shift = Vec2::new(dir.dot(right) / pixel.x, -dir.dot(up) / pixel.y) * offset as f32;
    let c = centroid(&img, 1);
    eprintln!(
        "sphere at {center}: {n} px vs {expected:.1}, centroid {c} vs {}",
        foot + shift
    );
    assert!(
        c.distance(foot + shift) < 1.0,
        "sphere at {center}: centroid {c}, ellipse centre {}",
        foot + shift
    );
    (n, expected)
}

#[test]
fn sphere_shadow_is_the_cone_section_ellipse() {
    let stage = Stage::default();
    // On the axis: a disc of radius R·D/√(d² − R²) (D = 8, d = 4, R = 0.4: 0.8040 m).
    let center = Vec3::new(0.0, 1.3, 3.0);
    let (area, offset, _) = cone_section(&stage, center, 0.4);
    let r = 0.4 * 8.0 / (16.0f64 - 0.16).sqrt();
    assert!(
        (area / (std::f64::consts::PI * r * r) - 1.0).abs() < 1e-6 && offset.abs() < 1e-6,
        "{area} {offset}"
    );
    check_sphere(&stage, center, 0.4);
    // Slightly off the axis on the default stage.
    check_sphere(&stage, Vec3::new(0.3, 1.1, 3.0), 0.4);
    // Strongly tilted (θ = 45°): an ellipse with axes 1.485 m × 1.03 m, three times the area
    // of the on-axis disc at the same distance.
    let mut wide = Stage {
        light: Vec3::new(0.0, 1.3, 3.0),
        ..Stage::default()
    };
    wide.screen.center = Vec3::new(2.0, 1.3, -1.0);
    wide.screen.width = 12.0;
    wide.screen.height = 12.0;
    wide.screen.resolution = [512, 512];
    let center = Vec3::new(2.0, 1.3, 1.0);
    let (area, _, _) = cone_section(&wide, center, 0.5);
    let d2 = 8.0f64;
    let disc = std::f64::consts::PI * 16.0 * 0.25 / (d2 - 0.25);
    assert!(area / disc > 2.5, "{area} {disc}");
    check_sphere(&wide, center, 0.5);
}

#[test]
fn triangles_sharing_edges_through_pixel_centres_cover_each_centre_once() {
    let stage = exact_stage();
    // A fan of 8 triangles around the pixel centre (32.5, 32.5) filling the square
    // [12.5, 52.5]²: horizontal, vertical and diagonal shared edges all run through centres.
    let ring = [
        (52.5, 32.5),
        (52.5, 52.5),
        (32.5, 52.5),
        (12.5, 52.5),
        (12.5, 32.5),
        (12.5, 12.5),
        (32.5, 12.5),
        (52.5, 12.5),
    ];
    let mut positions = vec![at_pixel(32.5, 32.5)];
    positions.extend(ring.iter().map(|&(x, y)| at_pixel(x, y)));
    for (p, &(x, y)) in positions[1..].iter().zip(&ring) {
        assert_eq!(stage.project(*p).unwrap(), Vec2::new(x, y));
    }
    // One actor per triangle, alternating windings.
    let fans: Vec<Vec<u32>> = (0..8u32)
        .map(|k| {
            let (a, b) = (1 + k, 1 + (k + 1) % 8);
            if k % 2 == 0 {
                vec![0, a, b]
            } else {
                vec![0, b, a]
            }
        })
        .collect();
    let actors: Vec<ActorMesh<'_>> = fans
        .iter()
        .map(|indices| ActorMesh {
            positions: &positions,
            indices,
        })
        .collect();
    let img = render(&stage, &actors);
    for y in 0..64u32 {
        for x in 0..64u32 {
            // Top-left rule: left and top sides of the square in, right and bottom out.
            let inside = (12..52).contains(&x) && (12..52).contains(&y);
            let bits = img.get(x, y).unwrap().count_ones();
            assert_eq!(bits, u32::from(inside), "pixel ({x}, {y})");
        }
    }
    assert_eq!(count(&img, u32::MAX), 40 * 40);

    // A quad split along the diagonal A–C through the centres (k + ½, k + ½), one bit per half.
    let quad = [(10.5, 10.5), (55.25, 7.75), (50.5, 50.5), (4.0, 58.5)];
    let positions: Vec<Vec3> = quad.iter().map(|&(x, y)| at_pixel(x, y)).collect();
    let half_a = [0, 1, 2];
    let half_b = [0, 3, 2]; // opposite winding
    let split_ac = render(
        &stage,
        &[
            ActorMesh {
                positions: &positions,
                indices: &half_a,
            },
            ActorMesh {
                positions: &positions,
                indices: &half_b,
            },
        ],
    );
    assert_eq!(
        count(&split_ac, 1) + count(&split_ac, 2),
        count(&split_ac, 3)
    );
    for k in 11..50u32 {
        assert_eq!(split_ac.get(k, k).unwrap().count_ones(), 1, "diagonal {k}");
    }
    // The other diagonal gives the same union: no holes along A–C.
    let split_bd = [0, 1, 3, 1, 2, 3];
    let whole = render(
        &stage,
        &[ActorMesh {
            positions: &positions,
            indices: &split_bd,
        }],
    );
    for (k, (&a, &b)) in split_ac.bits.iter().zip(&whole.bits).enumerate() {
        assert_eq!(a != 0, b != 0, "pixel {k}");
    }
    assert!(count(&whole, 1) > 1500, "{}", count(&whole, 1));
}

#[test]
fn actors_get_independent_bits_and_reduce_matches_single_renders() {
    let stage = Stage::default();
    let (plate_pos, plate_idx) = plate(Vec3::new(0.2, 1.5, 3.0), 0.6, 0.3);
    let (ball_pos, ball_idx) = uv_sphere(Vec3::new(-0.1, 1.2, 2.5), 0.35, 48, 24);
    let plate_mesh = ActorMesh {
        positions: &plate_pos,
        indices: &plate_idx,
    };
    let ball_mesh = ActorMesh {
        positions: &ball_pos,
        indices: &ball_idx,
    };
    let alone_plate = render(&stage, &[plate_mesh]);
    let alone_ball = render(&stage, &[ball_mesh]);
    let both = render(&stage, &[plate_mesh, ball_mesh]);
    for ((&p, &b), &m) in alone_plate
        .bits
        .iter()
        .zip(&alone_ball.bits)
        .zip(&both.bits)
    {
        assert_eq!(m, p | (b << 1));
    }
    let overlap = count(&both, 1) + count(&both, 2) - count(&both, 3);
    assert!(overlap > 500, "overlap {overlap}");
    let [w, h] = stage.screen.resolution;
    let target = vec![0u32; both.bits.len()];
    let counts = coverage_counts_cpu(w, h, &both.bits, &target).unwrap();
    assert_eq!(counts[0].actor_area[0] as usize, count(&alone_plate, 1));
    assert_eq!(counts[0].actor_area[1] as usize, count(&alone_ball, 1));
    assert_eq!(counts[0].union_area as usize, count(&both, 3));
    assert_eq!(counts[0].xor_area, counts[0].union_area);
}

#[test]
fn parallel_equals_serial_on_a_random_soup() {
    let stage = Stage::default();
    let mut rng = StdRng::seed_from_u64(0x5eed);
    let meshes: Vec<(Vec<Vec3>, Vec<u32>)> = (0..6)
        .map(|_| {
            let positions: Vec<Vec3> = (0..600)
                .map(|_| {
                    Vec3::new(
                        rng.random_range(-3.0..3.0),
                        rng.random_range(-1.0..4.0),
                        rng.random_range(-2.0..8.0),
                    )
                })
                .collect();
            let indices = (0..900).map(|_| rng.random_range(0..600)).collect();
            (positions, indices)
        })
        .collect();
    let actors: Vec<ActorMesh<'_>> = meshes
        .iter()
        .map(|(positions, indices)| ActorMesh { positions, indices })
        .collect();
    let mut serial = ShadowImage::default();
    let serial_stats = rasterize_actors_serial(&stage, &actors, &mut serial).unwrap();
    assert!(serial_stats.unprojectable > 0 && serial_stats.rasterized > 500);
    assert!(count(&serial, u32::MAX) > 10_000);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(4)
        .build()
        .unwrap();
    let mut rasterizer = Rasterizer::new();
    let mut parallel = ShadowImage::for_stage(&stage);
    let buffer = parallel.bits.as_ptr();
    for _ in 0..2 {
        let stats = pool
            .install(|| rasterizer.rasterize(&stage, &actors, &mut parallel))
            .unwrap();
        assert_eq!(stats, serial_stats);
        assert!(parallel.bits == serial.bits);
        assert_eq!(parallel.bits.as_ptr(), buffer, "image reallocated");
    }
}

#[test]
fn bad_input_is_an_error_naming_actor_and_triangle() {
    let stage = Stage::default();
    let (positions, _) = plate(Vec3::new(0.0, 1.3, 3.0), 0.5, 0.0);
    let good = [0, 1, 2];
    let bad = [0, 1, 2, 0, 2, 4];
    let actors = [
        ActorMesh {
            positions: &positions,
            indices: &good,
        },
        ActorMesh {
            positions: &positions,
            indices: &bad,
        },
    ];
    let mut img = ShadowImage::default();
    let e = rasterize_actors(&stage, &actors, &mut img).unwrap_err();
    assert!(
        matches!(
            e,
            RasterError::IndexOutOfRange {
                actor: 1,
                triangle: 1,
                corner: 2,
                index: 4,
                vertex_count: 4
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("actor 1, triangle 1"), "{e}");
    let ragged = [0, 1];
    let e = rasterize_actors_serial(
        &stage,
        &[ActorMesh {
            positions: &positions,
            indices: &ragged,
        }],
        &mut img,
    )
    .unwrap_err();
    assert!(
        matches!(e, RasterError::RaggedIndices { actor: 0, len: 2 }),
        "{e}"
    );
    let many = vec![actors[0]; 33];
    let e = rasterize_actors(&stage, &many, &mut img).unwrap_err();
    assert!(
        matches!(e, RasterError::TooManyActors { count: 33, max: 32 }),
        "{e}"
    );
    // 32 actors are fine and all land on the same pixels.
    let img32 = render(&stage, &many[..32]);
    assert_eq!(count(&img32, u32::MAX), count(&img32, 1 << 31));
    assert!(img32.bits.contains(&u32::MAX));
}

/// Convex hull (counter-clockwise in x-right/y-up terms, collinear points dropped) of integer
/// points, by the monotone chain.
fn convex_hull(mut pts: Vec<(i32, i32)>) -> Vec<(i32, i32)> {
    pts.sort_unstable();
    pts.dedup();
    let cross = |o: (i32, i32), a: (i32, i32), b: (i32, i32)| {
        i64::from(a.0 - o.0) * i64::from(b.1 - o.1) - i64::from(a.1 - o.1) * i64::from(b.0 - o.0)
    };
    let mut hull: Vec<(i32, i32)> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(i32, i32)>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

#[test]
fn random_convex_polygons_on_the_half_pixel_grid_are_watertight() {
    let stage = exact_stage();
    let mut rng = StdRng::seed_from_u64(7);
    let mut on_edge_polygons = 0;
    for _ in 0..200 {
        // Vertices on the half-pixel grid: many edges run exactly through pixel centres.
        let pts = (0..12)
            .map(|_| (rng.random_range(-4..132), rng.random_range(-4..132)))
            .collect();
        let hull = convex_hull(pts);
        if hull.len() < 4 || hull.len() > 33 {
            continue;
        }
        let positions: Vec<Vec3> = hull
            .iter()
            .map(|&(x, y)| at_pixel(x as f32 / 2.0, y as f32 / 2.0))
            .collect();
        let n = hull.len() as u32;
        // Two fan triangulations (from vertex 0 and from vertex n/2), one actor per triangle.
        let fans: Vec<Vec<Vec<u32>>> = [0, n / 2]
            .iter()
            .map(|&apex| {
                (1..n - 1)
                    .map(|k| vec![apex, (apex + k) % n, (apex + k + 1) % n])
                    .collect()
            })
            .collect();
        let images: Vec<ShadowImage> = fans
            .iter()
            .map(|fan| {
                let actors: Vec<ActorMesh<'_>> = fan
                    .iter()
                    .map(|indices| ActorMesh {
                        positions: &positions,
                        indices,
                    })
                    .collect();
                render(&stage, &actors)
            })
            .collect();
        for (k, (a, b)) in images[0].bits.iter().zip(&images[1].bits).enumerate() {
            assert!(
                a.count_ones() <= 1 && b.count_ones() <= 1,
                "pixel {k}: {a:b} {b:b}"
            );
            assert_eq!(*a != 0, *b != 0, "pixel {k}: the two triangulations differ");
        }
        // Shared fan edges through centres do occur (else the test would prove little).
        let hits = hull.iter().skip(2).take(hull.len() - 3).any(|&(x, y)| {
            let (dx, dy) = (x - hull[0].0, y - hull[0].1);
            let g = gcd(dx.unsigned_abs(), dy.unsigned_abs()) as i32;
            let (sx, sy) = (dx / g, dy / g);
            (0..=g).any(|t| (hull[0].0 + t * sx) % 2 == 1 && (hull[0].1 + t * sy) % 2 == 1)
        });
        on_edge_polygons += usize::from(hits);
    }
    assert!(on_edge_polygons > 50, "{on_edge_polygons}");
}

fn gcd(a: u32, b: u32) -> u32 {
    if b == 0 { a.max(1) } else { gcd(b, a % b) }
}
