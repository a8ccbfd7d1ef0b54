use super::*;

fn config_text() -> String {
    enclose_core::config::fixture::three_agents("fox", 1000)
}

fn record(tick: u64, agents: Vec<Vec2>, s_o: f64, alpha_o: f64) -> TickRecord {
    TickRecord {
        tick,
        t: tick as f64 * 0.01,
        target: Vec2::new(0.5, 0.3),
        agents,
        alpha_o,
        s_o,
        gamma: 0.0,
        gamma_minus: 0.0,
        centroid_distance: f64::NAN,
        headings: Vec::new(),
    }
}

/// After an exclusion the failed robot is drawn grey and labelled, and the pattern drawn
/// is the survivors' own, placed at their fit.
#[test]
fn an_excluded_robot_is_drawn_apart_and_the_survivors_pattern_placed() {
    let config = Config::from_toml_str(&config_text()).unwrap();
    let mut views = Views::new(&config);
    let all = record(
        5,
        vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(3.0, 3.0),
        ],
        1.0,
        0.0,
    );
    let two = record(5, vec![Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0)], 1.0, 0.0);
    let places = [Vec2::new(-0.5, 0.0), Vec2::new(0.5, 0.0)];
    let survivors = Survivors {
        excluded: &[2],
        record: &two,
        pattern: &places,
    };
    let scene = views.tick(&all, false, &[], Some(survivors)).scene;
    let agents = &scene.entities[0];
    assert_eq!(agents.spheres[2].color, EXCLUDED);
    assert_eq!(agents.spheres[0].color, AGENT);
    assert_eq!(agents.texts[2].text, "2 (excluded)");
    let pattern = &scene.entities[2];
    // Two places (and the centroid), on the survivors.
    assert_eq!(pattern.spheres.len(), 3);
    assert!((pattern.spheres[0].pose.position.x - 0.0).abs() < 1e-12);
    assert!((pattern.spheres[1].pose.position.x - 1.0).abs() < 1e-12);
}

#[test]
fn the_placed_pattern_lies_on_agents_in_formation() {
    let config = Config::from_toml_str(&config_text()).unwrap();
    let views = Views::new(&config);
    let (s, alpha, shift) = (2.5, 0.7, Vec2::new(-3.0, 4.0));
    let agents: Vec<Vec2> = config
        .pattern
        .offsets()
        .iter()
        .map(|c| shift + s * rotate(*c, alpha))
        .collect();
    let placed = views
        .placed_pattern(&record(3, agents.clone(), s, alpha))
        .unwrap();
    for (p, q) in placed.iter().zip(&agents) {
        assert!((p - q).norm() < 1e-12, "{p} against {q}");
    }
    assert!(views
        .placed_pattern(&record(3, agents, f64::NAN, alpha))
        .is_none());
}

#[test]
fn paths_are_written_every_stride_and_at_the_end_with_bounded_points() {
    let config = Config::from_toml_str(&config_text()).unwrap();
    let mut views = Views::new(&config);
    let stride = views.path_stride();
    assert_eq!(stride, 8);
    let agents = vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(0.0, 1.0),
    ];
    let mut written = 0;
    for tick in 0..=1000 {
        let r = record(tick, agents.clone(), 1.0, 0.0);
        let v = views.tick(&r, tick == 1000, &[], None);
        assert_eq!(v.scene.entities.len(), 3);
        assert_eq!(v.invariants.centroid_distance, None);
        if let Some(p) = v.paths {
            written += 1;
            let lines = &p.entities[0].lines;
            assert_eq!(lines.len(), 4);
            assert_eq!(lines[0].points.len(), written);
        }
    }
    assert_eq!(written, 126);
}

/// A unicycle's body is drawn from its axle centre to its controlled point, along its
/// heading; single integrators have none.
#[test]
fn unicycles_are_drawn_with_their_heading() {
    let text = config_text().replace(
        "[target]",
        "[unicycle]\noffset = 0.2\nv_max = 2.0\nomega_max = 8.0\nheadings = [0.0, 1.0, 2.0]\n[target]",
    );
    let text = text.replace("law = \"fixed\"", "law = \"fixed\"\nmodel = \"unicycle\"");
    let config = Config::from_toml_str(&text).unwrap();
    let mut views = Views::new(&config);
    let agents = vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(0.0, 1.0),
    ];
    let mut r = record(0, agents.clone(), 1.0, 0.0);
    r.headings = vec![0.0, std::f64::consts::FRAC_PI_2, -3.0];
    let scene = views.tick(&r, false, &[], None).scene;
    let body = &scene.entities[0].lines[0];
    assert_eq!(body.line_type, LineType::LineList);
    assert_eq!(body.points.len(), 6);
    for (k, (q, h)) in agents.iter().zip(&r.headings).enumerate() {
        let (axle, tip) = (body.points[2 * k], body.points[2 * k + 1]);
        assert!((tip.x - q.x).abs() < 1e-12 && (tip.y - q.y).abs() < 1e-12);
        let (dx, dy) = (tip.x - axle.x, tip.y - axle.y);
        assert!((dx.hypot(dy) - 0.2).abs() < 1e-12, "agent {k}");
        assert!(
            (dy.atan2(dx) - h).abs() < 1e-12,
            "agent {k}: {}",
            dy.atan2(dx)
        );
    }
    // Single integrators: no body.
    let mut plain = Views::new(&Config::from_toml_str(&config_text()).unwrap());
    assert!(plain.tick(&r, false, &[], None).scene.entities[0]
        .lines
        .is_empty());
}
