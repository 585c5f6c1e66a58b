//! `dpcs validate CASE`: the EN 50318 reference case, pass/fail per statistic.

use clap::ValueEnum;
use dpcs::study::validation::{en50318_case, en50318_catenary, en50318_table, EN50318_SPEEDS_KMH};

use crate::progress::{Progress, SizedProgress};
use crate::{Failure, RUN_FAILED};

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum ValidationCase {
    /// EN 50318:2002 reference case at 250 and 300 km/h.
    En50318,
}

pub(crate) fn validate(case: ValidationCase, json: bool) -> Result<(), Failure> {
    match case {
        ValidationCase::En50318 => {
            let catenary = en50318_catenary().map_err(|e| (RUN_FAILED, e.to_string()))?;
            let mut cases = Vec::new();
            for speed in EN50318_SPEEDS_KMH {
                let mut progress = Progress::new(0, &format!("EN 50318 at {speed} km/h"));
                let mut sized = SizedProgress(&mut progress, false);
                let c = en50318_case(&catenary, speed, &mut sized)
                    .map_err(|e| (RUN_FAILED, e.to_string()))?;
                drop(progress);
                if !json {
                    print!("{}", en50318_table(&c));
                }
                cases.push(c);
            }
            let all = cases.iter().all(|c| c.pass.all());
            if json {
                let text = serde_json::to_string_pretty(&cases)
                    .map_err(|e| (RUN_FAILED, e.to_string()))?;
                println!("{text}");
            }
            if all {
                Ok(())
            } else {
                Err((
                    RUN_FAILED,
                    "EN 50318: some statistics are outside the acceptance ranges".into(),
                ))
            }
        }
    }
}
