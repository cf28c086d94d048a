//! In-loop order selectors: the methods MOD is compared with (thesis 2.5,
//! 6.2) run inside the closed loop. Each sample the selector sees the
//! measured output and the controller's input; every `every` samples it
//! evaluates its criterion and, when another order wins, switches the
//! controller to it.

use crate::error::Result;
use crate::estimate::aud::Aud;
use crate::estimate::order_criteria::{best_of, Criteria, RlsBank};
use crate::estimate::rls::{Rls, RlsConfig};
use crate::order::controller::ModGpc;
use crate::order::machine::OrderChange;
use crate::sim::config::{initial_theta, ClosedLoopConfig, OrderSelector, SelectorEngine};

/// The candidate orders' state for a loop's selector.
enum Candidates {
    /// One RLS estimator per order; the controller takes the winner's θ and P.
    Bank(RlsBank),
    /// One AUD recursion for every order; the controller resizes its own estimator.
    Aud(Aud),
}

/// One loop's criterion selector.
pub(crate) struct InLoopSelector {
    candidates: Candidates,
    config: OrderSelector,
    forgetting: f64,
}

impl InLoopSelector {
    /// The selector of loop `index` of `cfg`, if that loop has one. Every
    /// bank member starts from its own order's initial model, like the
    /// controller.
    pub fn new(cfg: &ClosedLoopConfig, index: usize) -> Result<Option<Self>> {
        let l = &cfg.loops[index];
        let Some(sel) = l.selector else {
            return Ok(None);
        };
        let estimator = &l.controller.estimator;
        let candidates = if sel.engine == SelectorEngine::Aud {
            Candidates::Aud(Aud::new(sel.n_max, estimator.forgetting, estimator.p0)?)
        } else {
            let members = (sel.n_min..=sel.n_max)
                .map(|order| {
                    let theta0 = initial_theta(&cfg.plant, index, order, l.init, l.input_scale)?;
                    Rls::new(RlsConfig {
                        order,
                        theta0,
                        ..estimator.clone()
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            Candidates::Bank(RlsBank::from_estimators(
                sel.n_min,
                estimator.forgetting,
                members,
            )?)
        };
        Ok(Some(InLoopSelector {
            candidates,
            config: sel,
            forgetting: estimator.forgetting,
        }))
    }

    /// Feeds sample `k` at time `t` (measured `y`, controller input `u`)
    /// and, on an evaluation sample, switches `ctrl` to the winning order.
    pub fn update(
        &mut self,
        k: usize,
        t: f64,
        y: f64,
        u: f64,
        ctrl: &mut ModGpc,
    ) -> Result<Option<OrderChange>> {
        let sel = self.config;
        let current = ctrl.controller().order();
        match &mut self.candidates {
            Candidates::Bank(bank) => {
                bank.update(y, u)?;
                if k % sel.every == 0 {
                    let best = bank.best(sel.criterion);
                    if best != current {
                        let est = bank.estimator(best).cloned().expect("order in the bank");
                        ctrl.controller_mut().replace_estimator(est);
                        return Ok(Some(OrderChange {
                            t,
                            from: current,
                            to: best,
                            reason: format!("{:?} minimum (RLS bank)", sel.criterion),
                        }));
                    }
                }
            }
            Candidates::Aud(aud) => {
                aud.update(y, u)?;
                let warm = aud.samples() as usize > 2 * sel.n_max + 1;
                if warm && k % sel.every == 0 {
                    let criteria = aud_criteria(aud, sel, self.forgetting)?;
                    let best = best_of(&criteria, sel.criterion);
                    if best != current {
                        ctrl.controller_mut().set_order(best)?;
                        return Ok(Some(OrderChange {
                            t,
                            from: current,
                            to: best,
                            reason: format!("{:?} minimum (AUD)", sel.criterion),
                        }));
                    }
                }
            }
        }
        Ok(None)
    }
}

/// AIC/BIC/FPE over AUD's losses, with the effective window of forgetting λ.
fn aud_criteria(aud: &Aud, sel: OrderSelector, lambda: f64) -> Result<Vec<Criteria>> {
    let t = aud.samples() as f64;
    let n = if lambda < 1.0 {
        (1.0 - lambda.powf(t)) / (1.0 - lambda)
    } else {
        t
    };
    (sel.n_min..=sel.n_max)
        .map(|k| Ok(Criteria::new(k, f64::NAN, aud.loss(k)?, n)))
        .collect()
}
