//! Colours and shininess of each material, per avatar. Albedos are linear RGB (the
//! render target is sRGB, so the GPU encodes on write).

use facecast_face::Material;

/// How one material is shaded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shade {
    /// Linear RGB diffuse albedo.
    pub albedo: [f32; 3],
    /// Blinn-Phong specular strength.
    pub specular: f32,
    /// Blinn-Phong exponent.
    pub shininess: f32,
    /// Diffuse wrap: light reaching past the terminator, a cheap stand-in for the
    /// subsurface scattering of skin and lips (0 is Lambert).
    pub wrap: f32,
}

/// The shades of every material of one avatar.
#[derive(Clone, Debug, PartialEq)]
pub struct Palette {
    skin: [f32; 3],
    lip: [f32; 3],
    hair: [f32; 3],
    iris: [f32; 3],
}

/// sRGB 8-bit to linear, for writing colours as designers pick them.
fn srgb(r: u8, g: u8, b: u8) -> [f32; 3] {
    let f = |c: u8| {
        let c = c as f32 / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    [f(r), f(g), f(b)]
}

impl Palette {
    /// The palette of a built-in avatar by name; any other name (an OBJ avatar) gets
    /// the female preset's.
    pub fn for_avatar(name: &str) -> Palette {
        match name {
            "male" => Palette {
                skin: srgb(214, 164, 134),
                lip: srgb(170, 94, 86),
                hair: srgb(58, 40, 28),
                iris: srgb(92, 64, 40),
            },
            _ => Palette {
                skin: srgb(236, 190, 164),
                lip: srgb(190, 88, 96),
                hair: srgb(96, 58, 32),
                iris: srgb(62, 104, 140),
            },
        }
    }

    /// The shade of `material`.
    pub fn shade(&self, material: Material) -> Shade {
        let plain = |albedo: [f32; 3], specular: f32, shininess: f32, wrap: f32| Shade {
            albedo,
            specular,
            shininess,
            wrap,
        };
        match material {
            Material::Skin => plain(self.skin, 0.12, 20.0, 0.35),
            Material::Lip => plain(self.lip, 0.25, 40.0, 0.3),
            Material::Brow | Material::Hair => plain(self.hair, 0.08, 12.0, 0.0),
            Material::Sclera => plain(srgb(238, 234, 228), 0.6, 80.0, 0.2),
            Material::Iris => plain(self.iris, 0.6, 80.0, 0.0),
            Material::Pupil => plain(srgb(8, 8, 10), 0.6, 80.0, 0.0),
            Material::MouthInside => plain(srgb(92, 28, 32), 0.05, 10.0, 0.5),
            Material::Nostril => plain(srgb(60, 30, 28), 0.0, 1.0, 0.0),
            _ => plain(self.skin, 0.12, 20.0, 0.35),
        }
    }
}

/// The plain background, linear RGB: a soft blue-grey.
pub const BACKGROUND: [f64; 3] = [0.18, 0.21, 0.26];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_ends_and_middle() {
        assert_eq!(srgb(0, 0, 0), [0.0; 3]);
        assert!((srgb(255, 255, 255)[0] - 1.0).abs() < 1e-6);
        assert!((srgb(188, 188, 188)[0] - 0.5).abs() < 0.01);
    }

    #[test]
    fn the_two_presets_look_different_and_the_pupil_is_darkest() {
        let m = Palette::for_avatar("male");
        let f = Palette::for_avatar("female");
        assert_ne!(m, f);
        for p in [&m, &f] {
            let luma = |s: Shade| s.albedo.iter().sum::<f32>();
            let pupil = luma(p.shade(Material::Pupil));
            for mat in Material::ALL {
                if mat != Material::Pupil {
                    assert!(luma(p.shade(mat)) > pupil, "{mat:?}");
                }
            }
        }
    }
}
