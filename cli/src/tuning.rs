//! (Owned by the models/run work.)
