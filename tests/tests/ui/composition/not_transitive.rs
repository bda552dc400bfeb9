// A struct of another model that embeds a struct of a third one cannot be used: imports are not
// transitive, so this model cannot read the embedded fields.
use estimator_core::model;

#[model]
mod kinematics {
    pub struct State {
        pub p: f64,
        pub v: f64,
    }

    #[measurement]
    pub fn position(x: &State) -> f64 {
        x.p
    }
}

#[model]
mod biased {
    #[helpers]
    use super::kinematics::State as Kinematics;

    pub struct State {
        #[flatten]
        pub k: Kinematics,
        pub bias: f64,
    }

    #[measurement]
    pub fn position(x: &State) -> f64 {
        x.k.p + x.bias
    }
}

#[model]
mod reuse {
    #[helpers]
    use super::biased::State;

    #[measurement]
    pub fn bias(x: &State) -> f64 {
        x.bias
    }
}

fn main() {}
