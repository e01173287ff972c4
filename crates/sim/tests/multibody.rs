//! Acceptance tests of the multibody plant (DESIGN §10), each against a
//! closed form or an independent reference (`poise_wbc`'s CRBA and centroidal map
//! on a separate Data).

use nalgebra::{DVector, Vector2, Vector3};
use poise_humanoid::PdPosture;
use poise_rbd::{centroidal_map, crba, frame_velocity, BaseKind, Data, Model, ReferenceFrame};
use poise_sim::multibody::*;

const G: f64 = 9.81;

/// A single rigid box (one floating link), built from URDF text.
fn box_model(mass: f64, (lx, ly, lz): (f64, f64, f64)) -> Model {
    let (ixx, iyy, izz) = (
        mass * (ly * ly + lz * lz) / 12.0,
        mass * (lx * lx + lz * lz) / 12.0,
        mass * (lx * lx + ly * ly) / 12.0,
    );
    let urdf = format!(
        r#"<robot name="box"><link name="box"><inertial><origin xyz="0 0 0"/><mass value="{mass}"/>
        <inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>"#
    );
    Model::from_urdf_str(&urdf, BaseKind::Floating).unwrap()
}

fn box_corners((lx, ly, lz): (f64, f64, f64)) -> ContactGeometry {
    let (x, y, z) = (lx / 2.0, ly / 2.0, -lz / 2.0);
    ContactGeometry {
        feet: vec![FootPoints {
            link: "box".into(),
            points: vec![
                Vector3::new(x, y, z),
                Vector3::new(x, -y, z),
                Vector3::new(-x, y, z),
                Vector3::new(-x, -y, z),
            ],
        }],
        others: vec![],
    }
}

const BOX: (f64, f64, f64) = (0.4, 0.3, 0.2);

/// The box resting on a plane rising along +x by `theta`, bottom face parallel.
fn box_on_slope(theta: f64, mu: f64) -> MultibodyPlant {
    let model = box_model(10.0, BOX);
    let terrain = Terrain::pitched(theta.to_degrees()).unwrap();
    let mut params = ContactParams::for_mass(10.0, G, 4, 1e-3);
    params.mu = mu;
    let config = PlantConfig {
        contact: Some(params),
        ..PlantConfig::default()
    };
    let mut plant = MultibodyPlant::new(model, &box_corners(BOX), terrain, &config).unwrap();
    let mut q = poise_rbd::neutral(plant.model());
    // Rotation about y by −θ tilts the box's z axis onto the plane normal (−sin θ, 0, cos θ).
    q[4] = (-theta / 2.0).sin();
    q[6] = (theta / 2.0).cos();
    // Start at the static sinkage along the normal.
    plant.reset_above_terrain(&q, -1e-3 * theta.cos()).unwrap();
    plant
}

#[test]
fn box_rests_on_flat_ground_with_the_spring_law_sinkage() {
    let model = box_model(10.0, BOX);
    let mut plant = MultibodyPlant::new(model, &box_corners(BOX), Terrain::flat(), &PlantConfig::default()).unwrap();
    let q = poise_rbd::neutral(plant.model());
    plant.reset_above_terrain(&q, 0.01).unwrap(); // dropped from 1 cm
    for _ in 0..3000 {
        plant.step(&[]).unwrap();
    }
    let weight = plant.mass() * G;
    let fsum: f64 = plant.contacts().iter().map(|c| c.normal_force).sum();
    assert!(
        (fsum - weight).abs() / weight < 5e-3,
        "normal forces {fsum} N vs weight {weight} N"
    );
    // The spring law: each corner carries m g / 4 at depth m g / (4 k).
    let k = plant.contact_params().stiffness;
    let expected = weight / (4.0 * k);
    for c in plant.contacts() {
        assert!(
            (c.depth - expected).abs() / expected < 5e-3,
            "sinkage {} m vs {} m",
            c.depth,
            expected
        );
    }
    assert!((expected - 1e-3).abs() < 1e-12, "default stiffness gives 1 mm");
    assert!(!plant.non_foot_contact());
}

#[test]
fn box_sticks_on_a_10_degree_slope_with_mu_0_8() {
    let theta = 10f64.to_radians();
    let mut plant = box_on_slope(theta, 0.8);
    let c0 = plant.com();
    let mut c1 = c0;
    for k in 0..4000 {
        plant.step(&[]).unwrap();
        if k == 1999 {
            c1 = plant.com();
        }
        assert!(
            plant.contacts().iter().all(|c| c.in_contact && !c.sliding),
            "a corner slipped or lifted at step {k}"
        );
    }
    let c2 = plant.com();
    // Drift along the slope (its x direction in the plane).
    let along = Vector3::new(theta.cos(), 0.0, theta.sin());
    let drift = (c2 - c0).dot(&along).abs();
    assert!(drift <= 1e-3, "drift {drift} m over 2 s");
    // It really sticks: no creep once the stiction springs have taken the load.
    let creep = (c2 - c1).dot(&along).abs();
    assert!(creep < 1e-6, "creep {creep} m over the last second");
}

#[test]
fn contact_law_retuned_live_lets_a_sticking_box_slide_and_bad_laws_are_refused() {
    let theta = 20f64.to_radians();
    let mut plant = box_on_slope(theta, 0.8);
    let downhill = Vector3::new(-theta.cos(), 0.0, -theta.sin());
    for _ in 0..1000 {
        plant.step(&[]).unwrap();
    }
    assert!(
        plant.contacts().iter().all(|c| c.in_contact && !c.sliding),
        "μ = 0.8 holds on 20°"
    );
    let sticking = *plant.contact_params();
    let bad = sticking.damping(f64::NAN);
    assert!(matches!(
        plant.set_contact_params(bad),
        Err(PlantError::BadSetting { name: "damping", .. })
    ));
    assert_eq!(*plant.contact_params(), sticking, "a refused law leaves the old one");
    plant.set_contact_params(sticking.mu(0.2)).unwrap();
    assert_eq!(plant.contact_params().mu, 0.2);
    let c0 = plant.com();
    for _ in 0..1000 {
        plant.step(&[]).unwrap();
    }
    let slid = (plant.com() - c0).dot(&downhill);
    assert!(slid > 1e-2, "μ = 0.2 < tan 20°: the box slides, {slid} m in 0.5 s");
}

#[test]
fn box_slides_on_a_slope_steeper_than_atan_mu_at_the_coulomb_rate() {
    let (theta, mu) = (20f64.to_radians(), 0.2);
    assert!(theta.tan() > mu);
    let mut plant = box_on_slope(theta, mu);
    let downhill = Vector3::new(-theta.cos(), 0.0, -theta.sin());
    let speed = |plant: &mut MultibodyPlant, steps: usize| {
        for _ in 0..steps {
            plant.step(&[]).unwrap();
        }
        plant.com_velocity().dot(&downhill)
    };
    let v1 = speed(&mut plant, 1000); // t = 0.5 s
    let v2 = speed(&mut plant, 2000); // t = 1.5 s
    let a = (v2 - v1) / 1.0;
    let expected = G * (theta.sin() - mu * theta.cos());
    assert!(
        (a - expected).abs() / expected < 0.02,
        "sliding acceleration {a} vs g (sin θ − μ cos θ) = {expected}"
    );
    assert!(plant.contacts().iter().all(|c| c.sliding));
}

/// G1 floating without gravity or contact: spatial momentum (about the world
/// origin) and kinetic energy are conserved (momentum and energy from `poise_wbc` on a separate Data).
#[test]
fn free_floating_robot_conserves_momentum_and_energy() {
    let mut model = Robot::G1.model().unwrap();
    model.gravity = Vector3::zeros();
    let far = Terrain::new(vec![Plane::flat(-100.0)]).unwrap();
    let config = PlantConfig {
        limit_frequency: 0.0,
        ..PlantConfig::default()
    };
    let mut plant = MultibodyPlant::new(model.clone(), &ContactGeometry::of(Robot::G1), far, &config).unwrap();
    let q0 = Robot::G1.standing(&model);
    let v0 = DVector::from_fn(model.nv, |i, _| 0.8 * (1.3 * i as f64 + 0.4).sin());
    plant.reset(&q0, &v0).unwrap();
    let mut data = Data::new(&model);
    let mut measure = |q: &DVector<f64>, v: &DVector<f64>| {
        // Centroidal momentum [p; L_c], moved to the world origin: L_o = L_c + c × p.
        let hc = centroidal_map(&model, &mut data, q).unwrap() * v;
        let p = Vector3::new(hc[0], hc[1], hc[2]);
        let lo = Vector3::new(hc[3], hc[4], hc[5]) + data.com.cross(&p);
        let h = DVector::from_iterator(6, p.iter().chain(lo.iter()).copied());
        let m = crba(&model, &mut data, q).unwrap();
        (h, 0.5 * v.dot(&(m * v)))
    };
    let (h0, e0) = measure(plant.q(), plant.v());
    let tau = vec![0.0; plant.actuated()];
    let (mut dh, mut de) = (0.0f64, 0.0f64);
    for _ in 0..4000 {
        plant.step(&tau).unwrap();
        let (h, e) = measure(plant.q(), plant.v());
        dh = dh.max((&h - &h0).norm() / h0.norm());
        de = de.max((e - e0).abs() / e0);
    }
    println!("momentum drift {dh:e}, energy drift {de:e}");
    assert!(dh <= 1e-6, "relative momentum drift {dh:e}");
    assert!(de <= 1e-3, "relative kinetic energy drift {de:e}");
}

/// A push on a named link changes the linear momentum by its impulse (no gravity,
/// no contact): `m Δċ = F Δt`.
#[test]
fn push_on_a_link_delivers_its_impulse() {
    let mut model = Robot::G1.model().unwrap();
    model.gravity = Vector3::zeros();
    let far = Terrain::new(vec![Plane::flat(-100.0)]).unwrap();
    let mut plant = MultibodyPlant::new(
        model.clone(),
        &ContactGeometry::of(Robot::G1),
        far,
        &PlantConfig::default(),
    )
    .unwrap();
    plant
        .reset(&Robot::G1.standing(&model), &DVector::zeros(model.nv))
        .unwrap();
    let f = Vector3::new(30.0, -10.0, 5.0);
    plant
        .add_push("torso_link", f, Vector3::new(0.0, 0.0, 2.0), 0.01025, 0.1)
        .unwrap();
    let tau = vec![0.0; plant.actuated()];
    for _ in 0..400 {
        plant.step(&tau).unwrap();
    }
    let p = plant.com_velocity() * plant.mass();
    assert!(
        (p - f * 0.1).norm() / (f * 0.1).norm() < 1e-3,
        "momentum {p} vs impulse {}",
        f * 0.1
    );
    assert!(matches!(
        plant.add_push("no_such_link", f, Vector3::zeros(), 0.0, 1.0),
        Err(PlantError::UnknownLink(_))
    ));
}

/// The complete elliptic integral of the first kind by the arithmetic-geometric mean.
fn elliptic_k(k: f64) -> f64 {
    let (mut a, mut b) = (1.0f64, (1.0 - k * k).sqrt());
    for _ in 0..30 {
        (a, b) = ((a + b) / 2.0, (a * b).sqrt());
    }
    std::f64::consts::PI / (2.0 * a)
}

#[test]
fn fixed_base_pendulum_swings_with_the_exact_period_and_energy() {
    let (m, l, ic) = (2.0, 0.5, 0.01);
    let urdf = format!(
        r#"<robot name="pendulum"><link name="base"/>
        <link name="bob"><inertial><origin xyz="0 0 -{l}"/><mass value="{m}"/>
        <inertia ixx="{ic}" iyy="{ic}" izz="{ic}" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="hinge" type="revolute"><parent link="base"/><child link="bob"/>
        <axis xyz="0 1 0"/><limit lower="-3.1" upper="3.1" effort="10" velocity="100"/></joint></robot>"#
    );
    let model = Model::from_urdf_str(&urdf, BaseKind::Fixed).unwrap();
    let far = Terrain::new(vec![Plane::flat(-10.0)]).unwrap();
    let mut plant = MultibodyPlant::new(model, &ContactGeometry::default(), far, &PlantConfig::default()).unwrap();
    let theta0: f64 = 1.0;
    plant
        .reset(&DVector::from_element(1, theta0), &DVector::zeros(1))
        .unwrap();
    let inertia = ic + m * l * l;
    let energy = |th: f64, w: f64| 0.5 * inertia * w * w + m * G * l * (1.0 - th.cos());
    let e0 = energy(theta0, 0.0);
    let period = 4.0 * elliptic_k((theta0 / 2.0).sin()) / (m * G * l / inertia).sqrt();
    let mut crossings = Vec::new();
    let mut de = 0.0f64;
    let mut prev = theta0;
    while plant.time() < 3.5 * period {
        plant.step(&[0.0]).unwrap();
        let (th, w) = (plant.q()[0], plant.v()[0]);
        de = de.max((energy(th, w) - e0).abs() / e0);
        if prev < 0.0 && th >= 0.0 {
            // Upward zero crossing, linearly interpolated within the step.
            crossings.push(plant.time() - plant.dt() * th / (th - prev));
        }
        prev = th;
    }
    assert!(crossings.len() >= 3, "{} crossings", crossings.len());
    let measured = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    assert!(
        (measured - period).abs() / period < 5e-3,
        "period {measured} s vs exact {period} s"
    );
    assert!(de < 5e-3, "energy error {de:e}");
}

fn g1_plant(terrain: Terrain) -> (MultibodyPlant, PdPosture) {
    let model = Robot::G1.model().unwrap();
    let q = Robot::G1.standing(&model);
    let pd = PdPosture::new(&model, q.clone());
    let config = PlantConfig {
        imu_link: Some(Robot::G1.imu_link().into()),
        ..PlantConfig::default()
    };
    let mut plant = MultibodyPlant::new(model, &ContactGeometry::of(Robot::G1), terrain, &config).unwrap();
    plant.reset_above_terrain(&q, 0.02).unwrap();
    (plant, pd)
}

#[test]
fn g1_dropped_with_a_pd_posture_comes_to_rest_on_its_feet() {
    let (mut plant, pd) = g1_plant(Terrain::flat());
    let mut tau = vec![0.0; plant.actuated()];
    let mut z_late = 0.0;
    for k in 0..4000 {
        pd.torque(plant.q(), plant.v(), &mut tau);
        plant.step(&tau).unwrap();
        assert!(!plant.non_foot_contact(), "non-foot contact at step {k}");
        if k == 2999 {
            z_late = plant.com().z;
        }
    }
    // At rest: the height has settled and only a slow, small sway remains (the PD's
    // dampers are capped by the explicit step on light links, see PdPosture::new).
    assert!((plant.com().z - z_late).abs() < 1e-3, "COM height still changing");
    let weight = plant.mass() * G;
    let fz = plant.total_contact_force().z;
    assert!(
        (fz - weight).abs() / weight < 0.02,
        "contact force {fz} N vs weight {weight} N"
    );
    assert!(
        plant.com_velocity().norm() < 0.03,
        "COM still moving at {}",
        plant.com_velocity()
    );
    assert!(plant.v().amax() < 0.1, "rates up to {}", plant.v().amax());
    assert!(
        plant.contacts().iter().all(|c| c.in_contact && !c.sliding),
        "a sole corner lifted or slid"
    );
    // Each foot carries load and its COP is inside its sole rectangle.
    let model = plant.model();
    for (k, foot) in plant.feet().iter().enumerate() {
        let cop = plant.foot_cops()[k].expect("a loaded foot");
        let local = plant.data().o_m_f[foot.frame].inverse().act_point(&cop);
        let corners = poise_wbc::FootConfig::g1(k == 0).corners;
        let (lo, hi) = corners
            .iter()
            .fold((Vector2::repeat(f64::MAX), Vector2::repeat(f64::MIN)), |(lo, hi), c| {
                (lo.inf(&c.xy()), hi.sup(&c.xy()))
            });
        assert!(
            local.x >= lo.x && local.x <= hi.x && local.y >= lo.y && local.y <= hi.y,
            "foot {k} COP {local} outside [{lo}, {hi}]"
        );
        assert!(model.frames[foot.frame].name.contains("ankle_roll"));
    }
    // The overall COP is under the COM up to the sway's small acceleration
    // (x_cop = x_com − z_com ẍ_com / g).
    let (cop, com) = (plant.cop().unwrap(), plant.com());
    let lipm = com.xy() - plant.com_acceleration().xy() * (com.z / G);
    assert!((cop.xy() - lipm).norm() < 2e-3, "COP {cop} vs COM {com}");
    // Sinkage near the 1 mm design value.
    let deepest = plant.contacts().iter().map(|c| c.depth).fold(0.0, f64::max);
    assert!(deepest > 0.3e-3 && deepest < 3e-3, "sinkage {deepest}");
}

#[test]
fn malformed_inputs_give_typed_errors_and_leave_the_plant_usable() {
    let (mut plant, pd) = g1_plant(Terrain::flat());
    let mut twin = plant.clone();
    let n = plant.actuated();
    let mut tau = vec![0.0; n];
    let mut bad = tau.clone();
    bad[3] = f64::NAN;
    for k in 0..200 {
        pd.torque(plant.q(), plant.v(), &mut tau);
        if k % 50 == 10 {
            assert_eq!(plant.step(&bad), Err(PlantError::NonFiniteTorque { index: 3 }));
            assert_eq!(
                plant.step(&tau[1..]),
                Err(PlantError::TorqueSize {
                    expected: n,
                    got: n - 1
                })
            );
            assert_eq!(plant.set_dt(0.0), Err(PlantError::BadTimeStep(0.0)));
            assert_eq!(plant.set_dt(-1e-3), Err(PlantError::BadTimeStep(-1e-3)));
            assert!(matches!(plant.set_dt(f64::NAN), Err(PlantError::BadTimeStep(_))));
            assert!(matches!(
                plant.add_push("nope", Vector3::x(), Vector3::zeros(), 0.0, 1.0),
                Err(PlantError::UnknownLink(_))
            ));
            assert!(matches!(
                plant.reset(&DVector::zeros(3), &DVector::zeros(3)),
                Err(PlantError::BadState(_))
            ));
        }
        plant.step(&tau).unwrap();
        twin.step(&tau).unwrap();
        // Refused input changed nothing: the plant matches a twin that never saw it.
        assert_eq!(plant.q(), twin.q());
        assert_eq!(plant.v(), twin.v());
    }
    assert_eq!(plant.dt(), 5e-4);
    assert_eq!(
        Plane::from_point_normal(Vector3::zeros(), Vector3::zeros()),
        Err(PlantError::ZeroNormal)
    );
    assert_eq!(
        Plane::from_point_normal(Vector3::zeros(), Vector3::new(f64::NAN, 0.0, 1.0)),
        Err(PlantError::ZeroNormal)
    );
    let model = Robot::G1.model().unwrap();
    let config = PlantConfig {
        dt: 0.0,
        ..PlantConfig::default()
    };
    assert!(matches!(
        MultibodyPlant::new(model.clone(), &ContactGeometry::of(Robot::G1), Terrain::flat(), &config),
        Err(PlantError::BadTimeStep(_))
    ));
    let mut geometry = ContactGeometry::of(Robot::G1);
    geometry.others.push(("no_such_link".into(), Vector3::zeros()));
    assert!(matches!(
        MultibodyPlant::new(model, &geometry, Terrain::flat(), &PlantConfig::default()),
        Err(PlantError::UnknownLink(_))
    ));
}

#[test]
fn torques_saturate_at_the_urdf_limits_and_joint_limits_push_back() {
    // G1: every torque is clamped to its URDF effort limit.
    let (mut plant, _) = g1_plant(Terrain::flat());
    let model = plant.model().clone();
    let v0 = plant.actuated_offset();
    let tau: Vec<f64> = (0..plant.actuated())
        .map(|k| if k % 2 == 0 { 1e4 } else { -1e4 })
        .collect();
    plant.step(&tau).unwrap();
    for (k, t) in tau.iter().enumerate() {
        assert_eq!(plant.applied_torque()[k], t.signum() * model.effort_limit[v0 + k]);
    }
    // One joint about the vertical (gravity does no work), driven into its upper
    // limit at the saturated torque: it comes to rest where the limit spring
    // balances it, q = upper + τ_max / k with k = I ω² (ω = 500 rad/s, I the
    // joint's inertia about its axis).
    let (m, l, ic, effort, upper) = (1.0, 0.3, 0.002, 5.0, 0.5);
    let urdf = format!(
        r#"<robot name="turntable"><link name="base"/>
        <link name="arm"><inertial><origin xyz="{l} 0 0"/><mass value="{m}"/>
        <inertia ixx="{ic}" iyy="{ic}" izz="{ic}" ixy="0" ixz="0" iyz="0"/></inertial></link>
        <joint name="yaw" type="revolute"><parent link="base"/><child link="arm"/>
        <axis xyz="0 0 1"/><limit lower="-{upper}" upper="{upper}" effort="{effort}" velocity="100"/></joint></robot>"#
    );
    let model = Model::from_urdf_str(&urdf, BaseKind::Fixed).unwrap();
    let far = Terrain::new(vec![Plane::flat(-10.0)]).unwrap();
    let mut plant = MultibodyPlant::new(model, &ContactGeometry::default(), far, &PlantConfig::default()).unwrap();
    for _ in 0..4000 {
        plant.step(&[1e3]).unwrap();
    }
    assert_eq!(plant.applied_torque()[0], effort);
    let k = (ic + m * l * l) * 500.0 * 500.0;
    let expected = upper + effort / k;
    assert!(
        (plant.q()[0] - expected).abs() < 1e-3 * (expected - upper),
        "rest at {} vs {expected}",
        plant.q()[0]
    );
    assert!(plant.v()[0].abs() < 1e-9);
}

#[test]
fn sensors_read_the_truth_and_seeded_noise() {
    let (mut plant, pd) = g1_plant(Terrain::flat());
    let mut tau = vec![0.0; plant.actuated()];
    for _ in 0..3000 {
        pd.torque(plant.q(), plant.v(), &mut tau);
        plant.step(&tau).unwrap();
    }
    // The accelerometer against the IMU point's velocity differenced over one step
    // (world, from poise_wbc's frame velocity), minus gravity, in the IMU frame.
    let imu = plant.imu_frame();
    let vel = |plant: &MultibodyPlant| {
        let m = frame_velocity(plant.model(), plant.data(), imu, ReferenceFrame::LocalWorldAligned).unwrap();
        Vector3::new(m[0], m[1], m[2])
    };
    let before = vel(&plant);
    pd.torque(plant.q(), plant.v(), &mut tau);
    plant.step(&tau).unwrap();
    let mut exact = Sensors::new(&plant, None);
    let m = exact.read(&plant).clone();
    let accel = (vel(&plant) - before) / plant.dt();
    let expected = m.imu_orientation.inverse() * (accel - plant.model().gravity);
    assert!(
        (m.imu_linear_acceleration - expected).norm() < 0.02,
        "specific force {} vs differenced {expected}",
        m.imu_linear_acceleration
    );
    // Standing: close to +g up.
    assert!((m.imu_linear_acceleration.norm() - G).abs() < 0.2);
    let w = plant.data().o_m_f[imu].rotation.transpose() * {
        let m = frame_velocity(plant.model(), plant.data(), imu, ReferenceFrame::LocalWorldAligned).unwrap();
        Vector3::new(m[3], m[4], m[5])
    };
    assert!((m.imu_angular_velocity - w).norm() < 1e-12);
    // The feet's force sensors carry the weight.
    let fz: f64 = m
        .foot_wrench
        .iter()
        .zip(plant.feet())
        .map(|(w, f)| (plant.data().o_m_f[f.frame].rotation * w.fixed_rows::<3>(0)).z)
        .sum();
    assert!((fz - plant.mass() * G).abs() / (plant.mass() * G) < 0.01);
    assert_eq!(m.joint_position.len(), plant.actuated());
    // Noise: reproducible from the seed, zero-mean with the configured spread.
    let noise = SensorNoise::default();
    let (mut a, mut b) = (Sensors::new(&plant, Some(noise)), Sensors::new(&plant, Some(noise)));
    let (mut sum, mut sq, mut count) = (0.0, 0.0, 0.0);
    for _ in 0..200 {
        let ra = a.read(&plant).clone();
        assert_eq!(&ra, b.read(&plant));
        assert_eq!(a.truth(), &m);
        for (x, t) in ra.joint_position.iter().zip(m.joint_position.iter()) {
            sum += x - t;
            sq += (x - t) * (x - t);
            count += 1.0;
        }
    }
    let (mean, std) = (sum / count, (sq / count - (sum / count).powi(2)).sqrt());
    assert!(
        mean.abs() < 3.0 * noise.joint_position / count.sqrt() + 1e-12,
        "mean {mean}"
    );
    assert!(
        (std - noise.joint_position).abs() / noise.joint_position < 0.05,
        "std {std}"
    );
}

/// A drop from inside the ground or from orbit, and a push that ends before it
/// starts or starts before the run, are refused, and the plant is as it was.
#[test]
fn a_bad_drop_or_push_is_refused_and_the_plant_still_works() {
    let mut plant = box_on_slope(0.0, 0.8);
    let q = plant.q().clone();
    for clearance in [-1.0, 11.0, f64::NAN] {
        assert!(
            matches!(
                plant.reset_above_terrain(&q, clearance),
                Err(PlantError::BadSetting { name: "clearance", .. })
            ),
            "{clearance}"
        );
    }
    assert_eq!(plant.q(), &q);
    // Past friction's 78 N on the 10 kg box.
    let f = Vector3::new(300.0, 0.0, 0.0);
    for (start, duration) in [(0.1, -1.0), (0.1, 0.0), (-0.5, 0.1)] {
        assert!(
            plant.add_push("box", f, Vector3::zeros(), start, duration).is_err(),
            "{start} {duration}"
        );
    }
    plant.add_push("box", f, Vector3::zeros(), 0.0, 0.01).unwrap();
    let tau: Vec<f64> = Vec::new();
    for _ in 0..40 {
        plant.step(&tau).unwrap();
    }
    assert!(plant.v()[0] > 0.0, "the push moved the box: {}", plant.v()[0]);
}
