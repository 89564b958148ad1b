//! Scene files (`domains/<name>/scene.toml`): the bodies of a tabletop,
//! their shapes, poses and joints, the camera, where things may be placed,
//! and one rule per predicate of the domain saying how ground truth
//! computes it from the physics state.
//!
//! Everything is data: a new scene needs no code, only a file. Loading
//! checks cross references (joint parents, buttons, articulations) and
//! reports the file, line and column of the offending field.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

pub type V3 = [f32; 3];

/// A whole scene file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSpec {
    pub name: String,
    pub camera: Camera,
    /// More cameras; an object is visible when a ray from any camera reaches it.
    #[serde(default)]
    pub cameras: Vec<Camera>,
    #[serde(default)]
    pub gripper: GripperSpec,
    #[serde(rename = "body")]
    pub bodies: Vec<BodySpec>,
    /// Predicate name -> how ground truth computes it.
    pub predicates: BTreeMap<String, Rule>,
    /// Predicate name -> the tag each argument must carry for the atom to
    /// hold (`""`: any), so `is-open` is about drawers only even though a
    /// sliding door has a joint too.
    #[serde(default)]
    pub scope: BTreeMap<String, Vec<String>>,
    /// Scripted perturbations (`--perturb`), per task.
    #[serde(default, rename = "perturbation")]
    pub perturbations: Vec<PerturbationSpec>,
    /// What a person may do in the random disturbances of `--perturb`
    /// (scenes without scripted perturbations); everything by default.
    #[serde(default)]
    pub person: PersonSpec,
    /// The file and text the scene was read from, so that checks made
    /// later (against a domain and problem) can say where.
    #[serde(skip)]
    pub source: SceneSource,
    /// Points per object cloud (sampled from the object's depth pixels).
    #[serde(default = "cloud_points")]
    pub cloud_points: usize,
}

/// Where a scene came from (empty for scenes built in code).
#[derive(Clone, Debug, Default)]
pub struct SceneSource {
    pub file: PathBuf,
    pub text: String,
}

/// The random disturbances a person may cause (`[person]`): closing an
/// open joint, or moving a free object elsewhere on its support, each
/// limited to the listed bodies. An unset list allows every body; an empty
/// one forbids that kind of disturbance.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PersonSpec {
    /// Bodies whose joint a person may close (`[]`: none).
    #[serde(default)]
    pub close: Option<Vec<String>>,
    /// Free bodies a person may move.
    #[serde(default, rename = "move")]
    pub moves: Option<Vec<String>>,
}

impl PersonSpec {
    /// Whether a person may close `body`'s joint.
    pub fn may_close(&self, body: &str) -> bool {
        self.close.as_ref().is_none_or(|l| l.iter().any(|b| b == body))
    }

    /// Whether a person may move `body`.
    pub fn may_move(&self, body: &str) -> bool {
        self.moves.as_ref().is_none_or(|l| l.iter().any(|b| b == body))
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    pub position: V3,
    /// Also a depth camera (`sim/src/camera.rs`): what the observations'
    /// point clouds are made from.
    #[serde(default)]
    pub depth: Option<toml::Spanned<DepthCamera>>,
}

/// A pinhole depth camera at its `Camera`'s position.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepthCamera {
    /// The point the optical axis passes through.
    pub look_at: V3,
    /// Which way is up in the image (default +z).
    #[serde(default = "up")]
    pub up: V3,
    /// Image width and height, pixels.
    pub resolution: [u32; 2],
    /// Focal lengths, pixels.
    pub fx: f32,
    pub fy: f32,
    /// Principal point, pixels (default: the image centre).
    #[serde(default)]
    pub cx: Option<f32>,
    #[serde(default)]
    pub cy: Option<f32>,
    /// Standard deviation of Gaussian depth noise, metres (default 0).
    #[serde(default)]
    pub noise: f32,
    /// Farthest depth measured, metres.
    #[serde(default = "depth_range")]
    pub range: f32,
}

fn depth_range() -> f32 {
    4.0
}
fn cloud_points() -> usize {
    32
}

/// A disturbance a person causes once the named behavior has finished
/// (the paper's real-world perturbations), in the listed tasks only.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerturbationSpec {
    /// Task names (`task2`) this perturbation belongs to.
    pub tasks: Vec<String>,
    /// The behavior after whose first run it happens.
    pub after: String,
    pub action: PerturbAction,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum PerturbAction {
    /// Drive a jointed body (or an articulation's) to its lower limit; what is inside travels with it.
    Close(String),
    /// Drive it to its upper limit.
    Open(String),
    /// Put a free body on a free spot of another body's place region.
    Move { body: String, onto: String },
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GripperSpec {
    /// Where the gripper starts (and returns to between episodes).
    #[serde(default = "home")]
    pub home: V3,
    /// Height at which held objects and the free gripper travel.
    #[serde(default = "carry")]
    pub carry_height: f32,
    /// Fully open finger width (metres).
    #[serde(default = "max_width")]
    pub max_width: f32,
    /// Half extents of the closed fingers, the part that pushes.
    #[serde(default = "fingers")]
    pub fingers: V3,
    /// How far an object's grasp point may be from the fingers to be grasped.
    #[serde(default = "reach")]
    pub reach: f32,
}

fn home() -> V3 {
    [0.0, -0.1, 0.3]
}
fn carry() -> f32 {
    0.25
}
fn max_width() -> f32 {
    0.08
}
fn fingers() -> V3 {
    [0.01, 0.008, 0.02]
}
fn reach() -> f32 {
    0.035
}

impl Default for GripperSpec {
    fn default() -> Self {
        GripperSpec { home: home(), carry_height: carry(), max_width: max_width(), fingers: fingers(), reach: reach() }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BodyKind {
    Fixed,
    Dynamic,
}

/// One rigid body, named like the domain object it stands for (or any
/// other name for scenery such as a button or a cabinet).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    pub name: String,
    pub kind: BodyKind,
    pub position: V3,
    /// Rotation about the vertical axis, radians.
    #[serde(default)]
    pub yaw: f32,
    pub shapes: Vec<ShapeSpec>,
    /// Static atoms `(tag name)`, for type-like predicates (`is-block`).
    #[serde(default)]
    pub tags: Vec<String>,
    #[serde(default = "density")]
    pub density: f32,
    #[serde(default = "friction")]
    pub friction: f32,
    #[serde(default)]
    pub joint: Option<JointSpec>,
    /// A box, in the body's frame, that counts as "inside" this body.
    #[serde(default)]
    pub interior: Option<BoxSpec>,
    /// Where, in the body's frame, things are put on or in it: an x/y
    /// rectangle `[[x0, y0], [x1, y1]]` at the height of the support.
    #[serde(default)]
    pub place_region: Option<[[f32; 2]; 2]>,
    /// Can be grasped (dynamic bodies only).
    #[serde(default)]
    pub graspable: bool,
    /// The grasp point in the body's frame (default: its origin).
    #[serde(default)]
    pub grasp_point: V3,
    /// The jointed body whose joint this object reports (a cabinet and its
    /// sliding door).
    #[serde(default)]
    pub articulation: Option<String>,
    /// A light switched by pressing a button body.
    #[serde(default)]
    pub switch: Option<SwitchSpec>,
    /// RGB colour for recordings.
    #[serde(default = "grey")]
    pub color: V3,
    /// Holds water: fills when a running outlet is above its interior.
    #[serde(default)]
    pub fillable: bool,
    /// Water comes out of this body (a faucet head) while a switch is on.
    #[serde(default)]
    pub water: Option<WaterSpec>,
}

/// A water outlet: while `switch`'s body is switched on, water falls
/// straight down from `outlet` (body frame) and fills the fillable body
/// whose interior it falls into.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaterSpec {
    pub outlet: V3,
    pub switch: String,
}

fn density() -> f32 {
    400.0
}
fn friction() -> f32 {
    0.7
}
fn grey() -> V3 {
    [0.6, 0.6, 0.6]
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeSpec {
    pub cuboid: V3,
    #[serde(default)]
    pub offset: V3,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    pub half_extents: V3,
    #[serde(default)]
    pub offset: V3,
    /// The side things are taken out through (body frame; default up). A
    /// cabinet opening to the front is `[0, -1, 0]`: the gripper reaches in
    /// and pulls out horizontally instead of lifting through the top.
    #[serde(default = "up")]
    pub opening: V3,
}

fn up() -> V3 {
    [0.0, 0.0, 1.0]
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// Slides along `axis`; `q` in metres.
    #[default]
    Prismatic,
    /// Turns about `axis` (world frame) through `anchor`; `q` in radians,
    /// counter-clockwise about the axis, 0 at the body's declared pose.
    Revolute,
}

/// A joint to the world: `q = 0` at the body's declared pose, moving
/// along (prismatic) or about (revolute) `axis` within `limits`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    #[serde(default)]
    pub kind: JointKind,
    pub axis: V3,
    /// A point of the hinge line, body frame (revolute joints).
    #[serde(default)]
    pub anchor: V3,
    pub limits: [f32; 2],
    /// Where the fingers go to drive the joint towards its upper limit,
    /// in the body's frame (a gap behind a handle, or a knob to grasp).
    pub handle_up: V3,
    /// Where the fingers go to drive it towards its lower limit.
    pub handle_down: V3,
    /// Driven by grasping `handle_up`/`handle_down` (a sliding door) rather
    /// than by pushing against it (a drawer).
    #[serde(default)]
    pub grasped: bool,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SwitchSpec {
    pub button: String,
    #[serde(default)]
    pub on: bool,
}

/// How ground truth computes one predicate.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum Rule {
    /// `(p x)` iff `x` carries tag `p`.
    Tag,
    /// `(p x)` iff `x` is held by the gripper.
    Held,
    /// `(p x y)` iff `x` rests on the top of `y` and is inside nothing.
    On,
    /// `(p x y)` iff `On` and `y` carries the tag (`is-on` a table, `stacked` on a block).
    OnTagged(String),
    /// `(p x y)` iff not `On`.
    NotOn,
    /// `(p x y)` iff the centre of `x` is in the interior of `y`.
    Inside,
    /// `(p x)` iff a ray from the camera reaches `x`.
    Visible,
    /// `(p x y)` iff `x` intersects the region `y`'s joint sweeps.
    Blocking,
    /// `(p x)` iff `x`'s switch is on.
    SwitchOn,
    SwitchOff,
    /// `(p x)` iff `x`'s joint (or its articulation's) is above the value.
    JointAbove(f32),
    JointBelow(f32),
    /// `(p x)` iff `x` turned by more than the angle (radians, signed:
    /// positive is counter-clockwise seen from above) since the episode began.
    Turned(f32),
    /// `(p x)` iff `x` moved along `direction` by more than `distance` since the episode began.
    Moved {
        direction: V3,
        distance: f32,
    },
    /// `(p x)` iff `x` is fillable and has been filled with water (it stays filled).
    Filled,
    /// `(p x y)` iff `x`'s water outlet (or origin) is above `y`'s interior.
    Over,
    /// `(p x)` iff free body `x` intersects the region the named body's joint sweeps.
    Blocks(String),
    /// `(p x)` iff the named body's footprint fits nowhere on `x`'s place
    /// region clear of the other free bodies resting on `x` (the stove is
    /// blocked for the kettle while the pot stands on it).
    NoRoomFor(String),
    /// A static relation of any arity: `(p a b)` iff `["a", "b"]` is
    /// listed (`rack-of = { facts = [["top-rack", "dishwasher"]] }`). Nothing
    /// the robot does changes it, and noise never flips it.
    Facts(Vec<Vec<String>>),
}

impl Rule {
    /// How many arguments a predicate with this rule takes (`None`: a
    /// `facts` rule with no facts, which fits any arity).
    pub fn arity(&self) -> Option<usize> {
        match self {
            Rule::On | Rule::OnTagged(_) | Rule::NotOn | Rule::Inside | Rule::Blocking | Rule::Over => Some(2),
            Rule::Facts(f) => f.first().map(Vec::len),
            _ => Some(1),
        }
    }

    /// Whether the rule's atoms never change (tags and listed facts).
    pub fn is_static(&self) -> bool {
        matches!(self, Rule::Tag | Rule::Facts(_))
    }

    /// The rule as a scene file spells it, for messages.
    pub fn name(&self) -> &'static str {
        match self {
            Rule::Tag => "tag",
            Rule::Held => "held",
            Rule::On => "on",
            Rule::OnTagged(_) => "on-tagged",
            Rule::NotOn => "not-on",
            Rule::Inside => "inside",
            Rule::Visible => "visible",
            Rule::Blocking => "blocking",
            Rule::SwitchOn => "switch-on",
            Rule::SwitchOff => "switch-off",
            Rule::JointAbove(_) => "joint-above",
            Rule::JointBelow(_) => "joint-below",
            Rule::Turned(_) => "turned",
            Rule::Moved { .. } => "moved",
            Rule::Filled => "filled",
            Rule::Over => "over",
            Rule::Blocks(_) => "blocks",
            Rule::NoRoomFor(_) => "no-room-for",
            Rule::Facts(_) => "facts",
        }
    }
}

/// A scene file error with its location.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneError {
    pub file: PathBuf,
    /// 1-based line and column, when known.
    pub line: Option<(usize, usize)>,
    pub message: String,
    pub help: Option<String>,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some((l, c)) = self.line {
            write!(f, ":{l}:{c}")?;
        }
        write!(f, ": {}", self.message)?;
        if let Some(h) = &self.help {
            write!(f, "\n  help: {h}")?;
        }
        Ok(())
    }
}

impl std::error::Error for SceneError {}

/// Line and column (1-based, columns in characters: the grammar's one convention).
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let p = bladec_grammar::line_col(text, offset);
    (p.line as usize, p.column as usize)
}

/// Finds where `needle` (a quoted name) first appears, for errors about
/// cross references that the TOML parser cannot locate.
fn locate(text: &str, needle: &str) -> Option<(usize, usize)> {
    text.find(&format!("\"{needle}\""))
        .or_else(|| {
            // A bare key (`is-blocked = ...`), at the start of a line.
            let mut at = 0;
            text.split_inclusive('\n').find_map(|line| {
                let start = at;
                at += line.len();
                let rest = line.trim_start().strip_prefix(needle)?;
                rest.trim_start().starts_with('=').then_some(start + line.len() - line.trim_start().len())
            })
        })
        .map(|o| line_col(text, o))
}

/// A part a rule reads: its name, whether a body has it, and how to add it.
type PartNeeded = (&'static str, fn(&BodySpec) -> bool, &'static str);

impl SceneSpec {
    /// Parses and checks a scene; `file` names it in errors.
    pub fn parse(text: &str, file: &Path) -> Result<SceneSpec, SceneError> {
        let spec: SceneSpec = toml::from_str(text).map_err(|e| SceneError {
            file: file.to_path_buf(),
            line: e.span().map(|s| line_col(text, s.start)),
            message: e.message().trim().to_string(),
            help: Some("see docs/sim.md for the scene format".into()),
        })?;
        spec.check(text, file)?;
        Ok(SceneSpec { source: SceneSource { file: file.to_path_buf(), text: text.to_string() }, ..spec })
    }

    /// An error about `name` (a quoted value, a key, or a `[table]`
    /// header of the file), located in the file the scene was read from.
    pub fn error_at(&self, name: &str, message: String, help: &str) -> SceneError {
        let text = &self.source.text;
        let line = if name.starts_with('[') { text.find(name).map(|o| line_col(text, o)) } else { locate(text, name) };
        SceneError { file: self.source.file.clone(), line, message, help: Some(help.into()) }
    }

    pub fn load(path: &Path) -> Result<SceneSpec, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|e| SceneError {
            file: path.to_path_buf(),
            line: None,
            message: format!("cannot read the scene: {e}"),
            help: None,
        })?;
        Self::parse(&text, path)
    }

    fn check(&self, text: &str, file: &Path) -> Result<(), SceneError> {
        let err = |name: &str, message: String, help: &str| SceneError { file: file.to_path_buf(), line: locate(text, name), message, help: Some(help.into()) };
        for c in std::iter::once(&self.camera).chain(&self.cameras) {
            let Some(d) = &c.depth else { continue };
            if let Some(message) = d.get_ref().problem(c.position) {
                return Err(SceneError {
                    file: file.to_path_buf(),
                    line: Some(line_col(text, d.span().start)),
                    message: format!("depth camera: {message}"),
                    help: Some("see docs/sim.md (Depth camera) for the fields".into()),
                });
            }
        }
        if !(1..=4096).contains(&self.cloud_points) {
            return Err(err(
                "cloud_points",
                format!("cloud_points = {} is not between 1 and 4096", self.cloud_points),
                "the number of points sampled per object cloud",
            ));
        }
        let mut seen = BTreeMap::new();
        for (i, b) in self.bodies.iter().enumerate() {
            if seen.insert(b.name.as_str(), i).is_some() {
                return Err(err(&b.name, format!("body `{}` is declared twice", b.name), "body names must be unique"));
            }
            if b.shapes.is_empty() {
                return Err(err(&b.name, format!("body `{}` has no shapes", b.name), "add `shapes = [{ cuboid = [hx, hy, hz] }]`"));
            }
            if b.shapes.iter().any(|s| s.cuboid.iter().any(|&h| !h.is_finite() || h <= 0.0)) {
                return Err(err(&b.name, format!("body `{}` has a cuboid with a half extent that is not positive", b.name), "half extents are metres, > 0"));
            }
            if let Some(j) = &b.joint {
                if b.kind != BodyKind::Dynamic {
                    return Err(err(&b.name, format!("body `{}` has a joint but is not dynamic", b.name), "jointed bodies need `kind = \"dynamic\"`"));
                }
                if j.limits[0] > j.limits[1] || norm(j.axis) < 1e-6 {
                    return Err(err(
                        &b.name,
                        format!("body `{}`: the joint needs a non-zero axis and limits [low, high] with low <= high", b.name),
                        "e.g. `joint = { axis = [0, -1, 0], limits = [0, 0.2], ... }`",
                    ));
                }
                if j.kind == JointKind::Revolute && (j.limits[0] < -3.1 || j.limits[1] > 3.1) {
                    return Err(err(
                        &b.name,
                        format!("body `{}`: a revolute joint's limits must lie within [-3.1, 3.1] radians", b.name),
                        "angles are radians from the declared pose, e.g. `limits = [0.0, 1.5]`",
                    ));
                }
            }
            if b.graspable && b.kind != BodyKind::Dynamic {
                return Err(err(&b.name, format!("body `{}` is graspable but fixed", b.name), "only dynamic bodies can be grasped"));
            }
        }
        for b in &self.bodies {
            if let Some(a) = &b.articulation {
                match seen.get(a.as_str()) {
                    Some(&i) if self.bodies[i].joint.is_some() => {}
                    Some(_) => {
                        return Err(err(
                            a,
                            format!("body `{}` names `{a}` as its articulation, but `{a}` has no joint", b.name),
                            "the articulation must be a body with a `joint`",
                        ))
                    }
                    None => {
                        return Err(err(a, format!("body `{}` names an unknown articulation `{a}`", b.name), "declare that body, or remove `articulation`"))
                    }
                }
            }
            if let Some(s) = &b.switch {
                if !seen.contains_key(s.button.as_str()) {
                    return Err(err(&s.button, format!("the switch of `{}` names an unknown button `{}`", b.name, s.button), "declare the button as a body"));
                }
            }
            if let Some(w) = &b.water {
                match seen.get(w.switch.as_str()) {
                    Some(&i) if self.bodies[i].switch.is_some() => {}
                    Some(_) => {
                        return Err(err(
                            &w.switch,
                            format!("the water of `{}` is switched by `{}`, which has no switch", b.name, w.switch),
                            "give that body `switch = { button = ... }`",
                        ))
                    }
                    None => {
                        return Err(err(
                            &w.switch,
                            format!("the water of `{}` names an unknown switch body `{}`", b.name, w.switch),
                            "declare the switch as a body",
                        ))
                    }
                }
            }
            if b.interior.as_ref().is_some_and(|i| norm(i.opening) < 1e-6 || i.half_extents.iter().any(|&h| !h.is_finite() || h <= 0.0)) {
                return Err(err(
                    &b.name,
                    format!("body `{}`: the interior needs positive half extents and a non-zero `opening`", b.name),
                    "e.g. `interior = { half_extents = [0.1, 0.1, 0.1], opening = [0, -1, 0] }`",
                ));
            }
            if b.fillable && b.interior.is_none() {
                return Err(err(&b.name, format!("body `{}` is fillable but has no interior", b.name), "water fills the `interior` box; declare one"));
            }
        }
        let jointed = |n: &str| seen.get(n).is_some_and(|&i| self.bodies[i].joint.is_some());
        // A rule that reads a part of a body (a switch, a joint, water) must
        // apply to some body that has that part; otherwise its atoms are
        // false forever and a behavior achieving them replans without end.
        for (p, rule) in &self.predicates {
            let needs: Option<PartNeeded> = match rule {
                Rule::SwitchOn | Rule::SwitchOff => Some(("a switch", |b| b.switch.is_some(), "give the body `switch = { button = \"...\" }`")),
                Rule::JointAbove(_) | Rule::JointBelow(_) => {
                    Some(("a joint", |b| b.joint.is_some() || b.articulation.is_some(), "give the body a `joint` (or an `articulation` naming a jointed body)"))
                }
                Rule::Filled => Some(("a fillable interior", |b| b.fillable, "give the body `fillable = true` and an `interior`")),
                _ => None,
            };
            let Some((part, has, help)) = needs else { continue };
            let tag = self.scope.get(p).and_then(|t| t.first()).filter(|t| !t.is_empty());
            let applies = |b: &&BodySpec| tag.is_none_or(|t| b.tags.iter().any(|x| x == t));
            if !self.bodies.iter().filter(applies).any(has) {
                let which = tag.map_or("no body".to_string(), |t| format!("no body tagged `{t}`"));
                return Err(err(p, format!("the rule of `{p}` reads {part}, but {which} has one, so `{p}` could never hold"), help));
            }
        }
        for (p, rule) in &self.predicates {
            if let Rule::Blocks(n) = rule {
                if !jointed(n) {
                    return Err(err(
                        n,
                        format!("the rule of `{p}` names `{n}`, which is not a body with a joint"),
                        "`blocks` names the jointed body (a door) whose sweep is blocked",
                    ));
                }
            }
            if let Rule::NoRoomFor(n) = rule {
                if !seen.contains_key(n.as_str()) {
                    return Err(err(
                        p,
                        format!("the rule of `{p}` names an unknown body `{n}`"),
                        "`no-room-for` names the body that needs the room (the kettle)",
                    ));
                }
            }
        }
        for (p, rule) in &self.predicates {
            let Rule::Facts(facts) = rule else { continue };
            let arity = facts.first().map_or(0, Vec::len);
            for f in facts {
                if f.len() != arity || f.is_empty() {
                    return Err(err(
                        p,
                        format!("the facts of `{p}` have different numbers of arguments"),
                        "every fact lists the same number of bodies, e.g. `facts = [[\"a\", \"b\"], [\"c\", \"d\"]]`",
                    ));
                }
                if let Some(n) = f.iter().find(|n| !seen.contains_key(n.as_str())) {
                    return Err(err(
                        n,
                        format!("a fact of `{p}` names an unknown body `{n}`"),
                        "facts relate bodies of this scene (problem objects are bodies)",
                    ));
                }
            }
        }
        let person = [("close", &self.person.close), ("move", &self.person.moves)];
        for (kind, list) in person {
            for n in list.iter().flatten() {
                match self.body(n) {
                    None => return Err(err(n, format!("`[person]` lets a person {kind} an unknown body `{n}`"), "name bodies of this scene")),
                    Some(b) if kind == "close" && b.joint.is_none() => {
                        return Err(err(n, format!("`[person]` lets a person close `{n}`, which has no joint"), "name a body with a `joint`"))
                    }
                    Some(b) if kind == "move" && (b.kind != BodyKind::Dynamic || b.joint.is_some()) => {
                        return Err(err(n, format!("`[person]` lets a person move `{n}`, which is not a free body"), "name a dynamic body without a joint"))
                    }
                    _ => {}
                }
            }
        }
        for pt in &self.perturbations {
            let names: Vec<&str> = match &pt.action {
                PerturbAction::Close(n) | PerturbAction::Open(n) => vec![n],
                PerturbAction::Move { body, onto } => vec![body, onto],
            };
            for n in names {
                if !seen.contains_key(n) {
                    return Err(err(n, format!("a perturbation names an unknown body `{n}`"), "perturbations act on bodies of this scene"));
                }
            }
            match &pt.action {
                PerturbAction::Close(n) | PerturbAction::Open(n) if !jointed(n) && self.body(n).and_then(|b| b.articulation.as_ref()).is_none() => {
                    return Err(err(
                        n,
                        format!("a perturbation opens or closes `{n}`, which has no joint"),
                        "name a jointed body or one with an `articulation`",
                    ));
                }
                PerturbAction::Move { onto, .. } if self.body(onto).is_some_and(|b| b.place_region.is_none()) => {
                    return Err(err(
                        onto,
                        format!("a perturbation moves something onto `{onto}`, which has no place_region"),
                        "give that body a `place_region`",
                    ));
                }
                _ => {}
            }
        }
        Ok(())
    }

    pub fn body(&self, name: &str) -> Option<&BodySpec> {
        self.bodies.iter().find(|b| b.name == name)
    }

    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }
}

impl DepthCamera {
    /// What is wrong with this camera at `position`, if anything.
    fn problem(&self, position: V3) -> Option<String> {
        let [w, h] = self.resolution;
        if !(1..=4096).contains(&w) || !(1..=4096).contains(&h) {
            return Some(format!("resolution {w} x {h} is outside 1..=4096 pixels per side"));
        }
        if !(self.fx.is_finite() && self.fx > 0.0 && self.fy.is_finite() && self.fy > 0.0) {
            return Some(format!("focal lengths fx = {}, fy = {} must be positive pixels", self.fx, self.fy));
        }
        if !(self.noise.is_finite() && self.noise >= 0.0 && self.range.is_finite() && self.range > 0.0) {
            return Some(format!("noise = {} must be >= 0 and range = {} > 0 (metres)", self.noise, self.range));
        }
        let forward = [0, 1, 2].map(|k| self.look_at[k] - position[k]);
        if norm(forward) < 1e-6 {
            return Some("look_at is the camera's own position".into());
        }
        let cross = [
            forward[1] * self.up[2] - forward[2] * self.up[1],
            forward[2] * self.up[0] - forward[0] * self.up[2],
            forward[0] * self.up[1] - forward[1] * self.up[0],
        ];
        if norm(cross) < 1e-6 * norm(forward) {
            return Some("`up` is parallel to the viewing direction".into());
        }
        None
    }
}

pub fn norm(v: V3) -> f32 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_are_located() {
        let text = "name = \"x\"\ncamera = { position = [0, 0, 1] }\n[predicates]\n\n[[body]]\nname = \"a\"\nkind = \"wobbly\"\nposition = [0, 0, 0]\nshapes = [{ cuboid = [1, 1, 1] }]\n";
        let e = SceneSpec::parse(text, Path::new("s.toml")).expect_err("bad kind");
        assert_eq!(e.line.map(|l| l.0), Some(7), "{e}");
        assert!(e.message.contains("wobbly") || e.message.contains("variant"), "{e}");
    }

    const HEAD: &str = "name = \"x\"\ncamera = { position = [0, 0, 1] }\n";

    #[test]
    fn a_rule_reading_a_part_no_body_has_is_an_error_at_its_line() {
        let washer = "[[body]]\nname = \"washer\"\nkind = \"fixed\"\nposition = [0, 0, 0]\nshapes = [{ cuboid = [0.1, 0.1, 0.1] }]\ntags = [\"is-washer\"]\n";
        let text = format!("{HEAD}[predicates]\nrunning = \"switch-on\"\n[scope]\nrunning = [\"is-washer\"]\n{washer}");
        let e = SceneSpec::parse(&text, Path::new("s.toml")).expect_err("no switch");
        assert!(e.message.contains("the rule of `running` reads a switch, but no body tagged `is-washer` has one"), "{e}");
        assert_eq!(e.line, Some((4, 1)), "{e}");
        let text = format!("{HEAD}[predicates]\nis-open = {{ joint-above = 0.1 }}\n{washer}");
        assert!(SceneSpec::parse(&text, Path::new("s.toml")).expect_err("no joint").message.contains("reads a joint"));
    }

    #[test]
    fn a_blocks_rule_must_name_a_jointed_body() {
        let text = format!("{HEAD}[predicates]\nis-blocked-by = {{ blocks = \"shelf\" }}\n\n[[body]]\nname = \"shelf\"\nkind = \"fixed\"\nposition = [0, 0, 0]\nshapes = [{{ cuboid = [1, 1, 1] }}]\n");
        let e = SceneSpec::parse(&text, Path::new("s.toml")).expect_err("not jointed");
        assert_eq!(e.line, Some((4, 28)), "{e}");
        assert!(e.message.contains("not a body with a joint"), "{e}");
    }

    #[test]
    fn revolute_limits_water_switches_and_perturbations_are_checked() {
        let door = "[[body]]\nname = \"door\"\nkind = \"dynamic\"\nposition = [0, 0, 0]\nshapes = [{ cuboid = [0.1, 0.01, 0.1] }]\njoint = { kind = \"revolute\", axis = [0, 0, 1], limits = [0.0, 4.0], handle_up = [0, 0, 0], handle_down = [0, 0, 0] }\n";
        let e = SceneSpec::parse(&format!("{HEAD}[predicates]\n{door}"), Path::new("s.toml")).expect_err("limits");
        assert!(e.message.contains("within [-3.1, 3.1]") && e.line == Some((5, 8)), "{e}");
        let tap = "[[body]]\nname = \"tap\"\nkind = \"fixed\"\nposition = [0, 0, 0]\nshapes = [{ cuboid = [0.1, 0.1, 0.1] }]\nwater = { outlet = [0, 0, 0], switch = \"knob\" }\n";
        let e = SceneSpec::parse(&format!("{HEAD}[predicates]\n{tap}"), Path::new("s.toml")).expect_err("switch");
        assert!(e.message.contains("unknown switch body `knob`") && e.line == Some((9, 40)), "{e}");
        let pt = "[[perturbation]]\ntasks = [\"task1\"]\nafter = \"open-drawer\"\naction = { close = \"drawer\" }\n";
        let cup = "[[body]]\nname = \"cup\"\nkind = \"fixed\"\nposition = [0, 0, 0]\nshapes = [{ cuboid = [0.1, 0.1, 0.1] }]\n";
        let e = SceneSpec::parse(&format!("{HEAD}[predicates]\n{pt}{cup}"), Path::new("s.toml")).expect_err("perturbation");
        assert!(e.message.contains("unknown body `drawer`") && e.line == Some((7, 20)), "{e}");
    }

    #[test]
    fn unknown_button_is_reported_where_named() {
        let text = "name = \"x\"\ncamera = { position = [0, 0, 1] }\n[predicates]\n\n[[body]]\nname = \"led\"\nkind = \"fixed\"\nposition = [0, 0, 0]\nshapes = [{ cuboid = [1, 1, 1] }]\nswitch = { button = \"nope\" }\n";
        let e = SceneSpec::parse(text, Path::new("s.toml")).expect_err("unknown button");
        assert_eq!(e.line, Some((10, 21)), "{e}");
        assert!(e.to_string().contains("unknown button `nope`"), "{e}");
    }
}
