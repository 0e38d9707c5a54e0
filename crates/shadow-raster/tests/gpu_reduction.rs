//! The WGSL coverage reduction against the CPU reference, and an analytic case.

use shadow_raster::gpu::test_context;
use shadow_raster::reduce::{GpuCoverage, coverage_counts_cpu};

/// splitmix64: deterministic test data without a dependency.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A mask pixel: empty a third of the time, otherwise a few actor bits (sometimes all 32).
    fn mask_pixel(&mut self) -> u32 {
        let r = self.next();
        match r % 6 {
            0 | 1 => 0,
            2 => 1 << ((r >> 8) % 32),
            3 => u32::MAX,
            _ => (r >> 16) as u32,
        }
    }
}

#[test]
fn gpu_matches_cpu_on_random_masks() {
    let Some(ctx) = test_context("gpu_matches_cpu_on_random_masks") else {
        return;
    };
    let kernel = GpuCoverage::new(&ctx);
    let mut rng = SplitMix(0xC0FFEE);
    // (width, height, images): includes sizes that are not multiples of the workgroup size and
    // one (512x512) that makes threads loop over several pixels (grid stride).
    for &(w, h, n) in &[
        (1u32, 1u32, 1usize),
        (1, 1, 5),
        (257, 3, 2),
        (63, 65, 3),
        (512, 512, 1),
        (300, 7, 40),
    ] {
        let pixels = (w * h) as usize;
        let masks: Vec<u32> = (0..pixels * n).map(|_| rng.mask_pixel()).collect();
        let target: Vec<u32> = (0..pixels).map(|_| (rng.next() % 2) as u32).collect();
        let cpu = coverage_counts_cpu(w, h, &masks, &target).unwrap();
        let gpu = kernel.counts(&ctx, w, h, &masks, &target).unwrap();
        assert_eq!(cpu.len(), n);
        assert_eq!(gpu, cpu, "{w}x{h} x{n}");
        // Independent check of the CPU reference: total set bits per image.
        for (i, c) in cpu.iter().enumerate() {
            let image = &masks[i * pixels..(i + 1) * pixels];
            let bits: u32 = image.iter().map(|m| m.count_ones()).sum();
            assert_eq!(c.actor_area.iter().sum::<u32>(), bits);
            let covered = image.iter().filter(|&&m| m != 0).count() as u32;
            assert_eq!(c.union_area, covered);
        }
    }
    // An empty batch gives no counts; a target of the wrong size is an error, not a panic.
    assert!(kernel.counts(&ctx, 4, 4, &[], &[0; 16]).unwrap().is_empty());
    assert!(matches!(
        kernel.counts(&ctx, 4, 4, &[0; 16], &[0; 15]),
        Err(shadow_raster::ReduceError::TargetShape { len: 15, .. })
    ));
}

#[test]
fn gpu_disc_area_is_the_lattice_point_count() {
    let Some(ctx) = test_context("gpu_disc_area_is_the_lattice_point_count") else {
        return;
    };
    let kernel = GpuCoverage::new(&ctx);
    let (w, h) = (256u32, 256u32);
    let mut masks = vec![0u32; (w * h) as usize];
    let mut target = vec![0u32; (w * h) as usize];
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            let i = (y * w as i64 + x) as usize;
            let (dx, dy) = (x - 128, y - 128);
            if dx * dx + dy * dy <= 100 * 100 {
                masks[i] |= 1 << 2; // actor 2: disc of radius 100
                target[i] = 1;
            }
            if x >= 230 && y < 26 {
                masks[i] |= 1 << 5; // actor 5: 26x26 square outside the disc
            }
            if dx * dx + dy * dy <= 10 * 10 {
                masks[i] |= 1 << 31; // actor 31: disc of radius 10, inside actor 2
            }
        }
    }
    let gpu = kernel.counts(&ctx, w, h, &masks, &target).unwrap();
    // Lattice points in a disc of radius 100 (Gauss circle problem), close to pi * 100^2.
    assert_eq!(gpu[0].actor_area[2], 31417);
    assert_eq!(gpu[0].actor_area[31], 317);
    assert_eq!(gpu[0].actor_area[5], 26 * 26);
    assert_eq!(gpu[0].union_area, 31417 + 676);
    assert_eq!(gpu[0].xor_area, 676);
    assert_eq!(gpu, coverage_counts_cpu(w, h, &masks, &target).unwrap());
}
