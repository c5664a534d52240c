//! Assembly of models into ODE systems.
