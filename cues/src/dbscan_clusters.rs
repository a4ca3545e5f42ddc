//! `perc.cluster_dbscan`: the clustering stage with DBSCAN from `linfa-clustering`, the configurable alternative to HDBSCAN (paper §"Plane Removal and Clustering"): normals, features [x, y, z, αn], DBSCAN, centroids. The maths live in [`crate::cluster_dbscan`] and [`crate::normals`].

use guider_core::ParamSpec;

use crate::cluster_dbscan::{cluster, DbscanConfig, PARAMS};

/// The stage's parameters: the normals' keys, then DBSCAN's.
const STAGE_PARAMS: &[ParamSpec] = &[
    crate::cluster_stage::NORMAL_PARAMS[0],
    crate::cluster_stage::NORMAL_PARAMS[1],
    crate::cluster_stage::NORMAL_PARAMS[2],
    PARAMS[0],
    PARAMS[1],
];

fn build(t: &toml::Table) -> Result<guider_core::Stage, guider_core::ParamError> {
    let (normals, rest) = crate::cluster_stage::take_normals(t)?;
    let cfg: DbscanConfig = guider_core::params::parse(&rest)?;
    cfg.validate()?;
    let run: crate::cluster_stage::ClusterFn = Box::new(move |f, p| cluster(f, p, &cfg));
    Ok(guider_core::Stage::Cue(Box::new(
        crate::cluster_stage::ClusterStage::new(normals, run),
    )))
}

guider_core::inventory::submit! {
    guider_core::PluginSpec {
        name: "perc.cluster_dbscan",
        description: "Normals (k_nn within the radius), features [x, y, z, αn], DBSCAN (linfa-clustering), centroids",
        paper: "Plane Removal and Clustering: DBSCAN alternative to HDBSCAN (linfa-clustering)",
        params: STAGE_PARAMS,
        inputs: &[guider_core::PortSpec { name: "cloud", kind: guider_core::PortKind::Cloud, many: false, doc: "the object points P_obj (plane removed)" }],
        output: guider_core::PortKind::Cloud,
        build,
        module: module_path!(),
    }
}
