//! A [`Model`] written out as Rust source, so a build script can build the
//! model on the host and a firmware compile it into flash: no
//! [`Model::new`] at boot, no start-up cost.
//!
//! [`Model::write_rust_literal`] writes an expression that rebuilds the
//! model with [`Model::from_parts`] in a `const` or `static` initialiser.
//! Every number is written with `{:?}`, the shortest text that reads back
//! to the same bits (the sign of a zero included), so the compiled model
//! equals the written one bit for bit. Each struct is taken apart with an
//! exhaustive pattern: a field added to [`Model`] (or to one of its parts)
//! stops this file compiling until the writer writes it too, instead of
//! being silently dropped from generated models.

use core::fmt::{self, Debug, Write};

use super::{Body, JointKind, Limits, Model, Payload, Range, RigidInertia, Spin, MAX_SPINS};
use crate::friction::{Friction, LoadFriction};
use crate::spatial::{Mat3, PreRotation, Sym3, Transform, Vec3};
use crate::Real;

/// Every field of a [`Model`], public: what [`Model::from_parts`] takes.
/// For generated code only — [`Model::new`] is the way to build a model;
/// parts not made by it (written by [`Model::write_rust_literal`]) are not
/// validated.
#[doc(hidden)]
#[derive(Clone, Debug, PartialEq)]
#[allow(missing_docs)]
pub struct ModelParts<T, const N: usize> {
    pub bodies: [Body<T>; N],
    pub spins: [[Spin<T>; MAX_SPINS]; N],
    pub spin_count: [u8; N],
    pub friction: [Friction<T>; N],
    pub has_load_friction: bool,
    pub planar: bool,
    pub limits: [Limits<T>; N],
    pub gear_ratio: [T; N],
    pub efficiency: [T; N],
    pub gravity: Vec3<T>,
    pub joint_x_link: [Transform<T>; N],
    pub last_without_payload: RigidInertia<T>,
    pub payload: Option<Payload<T>>,
}

impl<T: Real, const N: usize> Model<T, N> {
    /// The model of `parts`, as written by [`Model::write_rust_literal`]
    /// (usable in a `const` or `static` initialiser). Not validated: for
    /// generated code, which writes the parts of a model [`Model::new`]
    /// built and validated.
    #[doc(hidden)]
    pub const fn from_parts(parts: ModelParts<T, N>) -> Self {
        let ModelParts {
            bodies,
            spins,
            spin_count,
            friction,
            has_load_friction,
            planar,
            limits,
            gear_ratio,
            efficiency,
            gravity,
            joint_x_link,
            last_without_payload,
            payload,
        } = parts;
        Model {
            bodies,
            spins,
            spin_count,
            friction,
            has_load_friction,
            planar,
            limits,
            gear_ratio,
            efficiency,
            gravity,
            joint_x_link,
            last_without_payload,
            payload,
        }
    }

    /// Writes a Rust block expression that evaluates to this model, bit for
    /// bit, at compile time: `{ use …; Model::from_parts(ModelParts { … }) }`
    /// with `gearbot_core::` paths, for `static MODEL: Model<f32, N> = …;`.
    /// The expression is indented by `indent` levels of four spaces after
    /// its first line, one field a line; rustfmt would lay it out otherwise,
    /// so a generated file marks it `#[rustfmt::skip]`.
    ///
    /// # Errors
    /// Only `w`'s.
    ///
    /// # Examples
    /// ```
    /// use gearbot_core::presets;
    /// let model = presets::planar_2r::<f32>(3).unwrap();
    /// let mut text = String::new();
    /// model.write_rust_literal(&mut text, 0).unwrap();
    /// assert!(text.starts_with("{\n    #[allow(unused_imports)]"));
    /// assert!(text.contains("Model::from_parts(ModelParts {"));
    /// ```
    pub fn write_rust_literal(&self, w: &mut impl Write, indent: usize) -> fmt::Result {
        let Model {
            bodies,
            spins,
            spin_count,
            friction,
            has_load_friction,
            planar,
            limits,
            gear_ratio,
            efficiency,
            gravity,
            joint_x_link,
            last_without_payload,
            payload,
        } = self;
        let mut o = Lit { w, indent };
        o.raw("{")?;
        o.indent += 1;
        // Every name a model can need; a model without load friction, a
        // range or a payload leaves some unused.
        o.line("#[allow(unused_imports)]")?;
        o.line("use gearbot_core::friction::{Friction, LoadFriction};")?;
        o.line("#[allow(unused_imports)]")?;
        o.line("use gearbot_core::model::{Body, JointKind, Limits, ModelParts, Payload, Range};")?;
        o.line("use gearbot_core::model::{RigidInertia, Spin};")?;
        o.line("use gearbot_core::spatial::{Mat3, PreRotation, Sym3, Transform, Vec3};")?;
        o.line("use gearbot_core::Model;")?;
        o.line("Model::from_parts(ModelParts {")?;
        o.indent += 1;
        o.list("bodies", bodies, write_body)?;
        o.list("spins", spins, |o, groups| o.list("", groups, write_spin))?;
        o.field("spin_count", spin_count)?;
        o.list("friction", friction, write_friction)?;
        o.field("has_load_friction", has_load_friction)?;
        o.field("planar", planar)?;
        o.list("limits", limits, write_limits)?;
        o.field("gear_ratio", gear_ratio)?;
        o.field("efficiency", efficiency)?;
        o.open("gravity")?;
        write_vec3(&mut o, gravity)?;
        o.list("joint_x_link", joint_x_link, write_transform)?;
        o.open("last_without_payload")?;
        write_inertia(&mut o, last_without_payload)?;
        o.open("payload")?;
        match payload {
            None => o.inline("None,")?,
            Some(p) => write_payload(&mut o, p)?,
        }
        o.indent -= 1;
        o.line("})")?;
        o.indent -= 1;
        o.line("}")
    }
}

/// The writer: indented lines, and values that open on the current line.
struct Lit<'w, W: Write> {
    w: &'w mut W,
    indent: usize,
}

impl<W: Write> Lit<'_, W> {
    fn raw(&mut self, s: &str) -> fmt::Result {
        self.w.write_str(s)
    }
    fn newline(&mut self) -> fmt::Result {
        self.w.write_char('\n')?;
        for _ in 0..self.indent {
            self.w.write_str("    ")?;
        }
        Ok(())
    }
    fn line(&mut self, s: &str) -> fmt::Result {
        self.newline()?;
        self.w.write_str(s)
    }
    /// Text right after an [`open`](Self::open)ed field name.
    fn inline(&mut self, s: &str) -> fmt::Result {
        self.w.write_str(s)
    }
    /// `name: ` on a new line (or nothing for an array item), the value to
    /// follow on the same line.
    fn open(&mut self, name: &str) -> fmt::Result {
        self.newline()?;
        if !name.is_empty() {
            write!(self.w, "{name}: ")?;
        }
        Ok(())
    }
    /// `name: value,` with `value` in `{:?}` (numbers: shortest
    /// round-trip; arrays of numbers and `bool`s read back as Rust).
    fn field(&mut self, name: &str, value: &impl Debug) -> fmt::Result {
        self.open(name)?;
        write!(self.w, "{value:?},")
    }
    /// `name: [` one item a line `],`.
    fn list<X>(
        &mut self,
        name: &str,
        items: &[X],
        mut item: impl FnMut(&mut Self, &X) -> fmt::Result,
    ) -> fmt::Result {
        self.open(name)?;
        self.w.write_char('[')?;
        self.indent += 1;
        for x in items {
            self.open("")?;
            item(self, x)?;
        }
        self.indent -= 1;
        self.line("],")
    }
}

fn write_body<W: Write, T: Real>(o: &mut Lit<'_, W>, b: &Body<T>) -> fmt::Result {
    let Body {
        kind,
        parent_x_joint,
        inertia,
        pre_rotation,
        angle_offset,
        offset_sin_cos,
    } = b;
    o.inline("Body {")?;
    o.indent += 1;
    o.open("kind")?;
    match kind {
        JointKind::Revolute => o.inline("JointKind::Revolute,")?,
        JointKind::Prismatic => o.inline("JointKind::Prismatic,")?,
    }
    o.open("parent_x_joint")?;
    write_transform(o, parent_x_joint)?;
    o.open("inertia")?;
    write_inertia(o, inertia)?;
    o.open("pre_rotation")?;
    write_pre_rotation(o, pre_rotation)?;
    o.field("angle_offset", angle_offset)?;
    o.field("offset_sin_cos", offset_sin_cos)?;
    o.indent -= 1;
    o.line("},")
}

fn write_spin<W: Write, T: Real>(o: &mut Lit<'_, W>, s: &Spin<T>) -> fmt::Result {
    let Spin {
        carrier,
        axis,
        h1,
        h2,
    } = s;
    write!(o.w, "Spin {{ carrier: {carrier:?}, axis: ")?;
    vec3_text(o, axis)?;
    write!(o.w, ", h1: {h1:?}, h2: {h2:?} }},")
}

fn write_friction<W: Write, T: Real>(o: &mut Lit<'_, W>, f: &Friction<T>) -> fmt::Result {
    let Friction {
        viscous,
        coulomb_positive,
        coulomb_negative,
        load,
    } = f;
    write!(
        o.w,
        "Friction {{ viscous: {viscous:?}, coulomb_positive: {coulomb_positive:?}, \
         coulomb_negative: {coulomb_negative:?}, load: "
    )?;
    match load {
        None => o.inline("None")?,
        Some(LoadFriction {
            coefficient,
            shaft_diameter,
        }) => write!(
            o.w,
            "Some(LoadFriction {{ coefficient: {coefficient:?}, shaft_diameter: {shaft_diameter:?} }})"
        )?,
    }
    o.inline(" },")
}

fn write_limits<W: Write, T: Real>(o: &mut Lit<'_, W>, l: &Limits<T>) -> fmt::Result {
    let Limits {
        position,
        velocity,
        torque,
    } = l;
    o.inline("Limits { position: ")?;
    match position {
        None => o.inline("None")?,
        Some(Range { min, max }) => write!(o.w, "Some(Range {{ min: {min:?}, max: {max:?} }})")?,
    }
    // `Option<f32>`'s Debug is `Some(1.5)` / `None`: Rust as written.
    write!(o.w, ", velocity: {velocity:?}, torque: {torque:?} }},")
}

fn write_payload<W: Write, T: Real>(o: &mut Lit<'_, W>, p: &Payload<T>) -> fmt::Result {
    let Payload {
        mass,
        radius,
        position,
    } = p;
    write!(
        o.w,
        "Some(Payload {{ mass: {mass:?}, radius: {radius:?}, position: {position:?} }}),"
    )
}

fn vec3_text<W: Write, T: Real>(o: &mut Lit<'_, W>, v: &Vec3<T>) -> fmt::Result {
    let Vec3 { x, y, z } = v;
    write!(o.w, "Vec3 {{ x: {x:?}, y: {y:?}, z: {z:?} }}")
}

fn write_vec3<W: Write, T: Real>(o: &mut Lit<'_, W>, v: &Vec3<T>) -> fmt::Result {
    vec3_text(o, v)?;
    o.inline(",")
}

fn mat3_text<W: Write, T: Real>(o: &mut Lit<'_, W>, r: &Mat3<T>) -> fmt::Result {
    let Mat3 { m } = r;
    write!(o.w, "Mat3 {{ m: {m:?} }}")
}

fn write_transform<W: Write, T: Real>(o: &mut Lit<'_, W>, t: &Transform<T>) -> fmt::Result {
    let Transform { rot, pos } = t;
    o.inline("Transform {")?;
    o.indent += 1;
    o.open("rot")?;
    mat3_text(o, rot)?;
    o.inline(",")?;
    o.open("pos")?;
    write_vec3(o, pos)?;
    o.indent -= 1;
    o.line("},")
}

fn write_inertia<W: Write, T: Real>(o: &mut Lit<'_, W>, r: &RigidInertia<T>) -> fmt::Result {
    let RigidInertia { mass, h, i_o } = r;
    let Sym3 {
        xx,
        yy,
        zz,
        xy,
        xz,
        yz,
    } = i_o;
    o.inline("RigidInertia {")?;
    o.indent += 1;
    o.field("mass", mass)?;
    o.open("h")?;
    write_vec3(o, h)?;
    o.open("i_o")?;
    write!(
        o.w,
        "Sym3 {{ xx: {xx:?}, yy: {yy:?}, zz: {zz:?}, xy: {xy:?}, xz: {xz:?}, yz: {yz:?} }},"
    )?;
    o.indent -= 1;
    o.line("},")
}

fn write_pre_rotation<W: Write, T: Real>(o: &mut Lit<'_, W>, p: &PreRotation<T>) -> fmt::Result {
    match p {
        PreRotation::Identity => o.inline("PreRotation::Identity,"),
        PreRotation::XQuarter => o.inline("PreRotation::XQuarter,"),
        PreRotation::XMinusQuarter => o.inline("PreRotation::XMinusQuarter,"),
        PreRotation::X { c, s } => write!(o.w, "PreRotation::X {{ c: {c:?}, s: {s:?} }},"),
        PreRotation::General(r) => {
            o.inline("PreRotation::General(")?;
            mat3_text(o, r)?;
            o.inline("),")
        }
    }
}
