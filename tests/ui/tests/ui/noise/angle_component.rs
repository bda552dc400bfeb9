// `angle = [i, …]` names components of z that exist, by integer literals.
use estimator_core::model;

#[model]
mod radar {
    use estimator_core::nalgebra::Vector2;

    pub struct State {
        pub x: f64,
        pub y: f64,
    }

    #[measurement(std = [0.5, 0.01], angle = [2])]
    pub fn range_bearing(s: &State) -> Vector2<f64> {
        Vector2::new(s.x.hypot(s.y), s.y.atan2(s.x))
    }

    #[measurement(std = [0.5, 0.01], angle = [ONE])]
    pub fn named(s: &State) -> Vector2<f64> {
        Vector2::new(s.x.hypot(s.y), s.y.atan2(s.x))
    }

    #[measurement(std = 0.01, angle = 1)]
    pub fn bare(s: &State) -> f64 {
        s.y.atan2(s.x)
    }

    pub const ONE: usize = 1;
}

fn main() {}
