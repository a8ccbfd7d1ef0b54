//! The certificates of a mutual-TLS deployment (`enclose secure-config --tls`): a CA of the
//! swarm's own, a server certificate for the router (its names: the endpoint's host and any
//! `--tls-names`), and a client certificate per process, generated in Rust with rcgen (ECDSA
//! P-256). The router then accepts only clients whose certificate this CA signed, and every
//! client checks that the router's certificate does; user/password and the ACL stay on top.
//!
//! The CA's private key is not written: to add a process, generate the deployment again.

use anyhow::{Context, Result};
use base64::Engine as _;
use rcgen::{
    BasicConstraints, Certificate, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa,
    KeyPair, KeyUsagePurpose,
};
use serde_json::{json, Value};

/// A certificate and its private key, PEM.
pub struct Identity {
    /// The certificate, PEM.
    pub cert_pem: String,
    /// Its private key, PEM (PKCS #8).
    pub key_pem: String,
}

/// The swarm's certificate authority.
pub struct Authority {
    cert: Certificate,
    key: KeyPair,
}

impl Authority {
    /// A fresh CA named for `swarm`.
    pub fn new(swarm: &str) -> Result<Self> {
        let key = KeyPair::generate().context("generating the CA's key")?;
        let mut p = CertificateParams::new(Vec::<String>::new())?;
        p.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
        p.distinguished_name
            .push(DnType::CommonName, format!("enclose CA of swarm {swarm}"));
        p.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
        let cert = p.self_signed(&key).context("signing the CA")?;
        Ok(Self { cert, key })
    }

    /// The CA's certificate, PEM (what every process trusts).
    pub fn cert_pem(&self) -> String {
        self.cert.pem()
    }

    /// A certificate for `name` signed by this CA: a server's for `names` (DNS names or IP
    /// addresses, checked by the clients), or a client's (its name is the common name).
    pub fn issue(&self, name: &str, server_names: Option<&[String]>) -> Result<Identity> {
        let key = KeyPair::generate().with_context(|| format!("generating {name}'s key"))?;
        let mut p = CertificateParams::new(server_names.unwrap_or(&[]).to_vec())
            .with_context(|| format!("the names of {name}'s certificate"))?;
        p.distinguished_name.push(DnType::CommonName, name);
        p.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        p.extended_key_usages = vec![if server_names.is_some() {
            ExtendedKeyUsagePurpose::ServerAuth
        } else {
            ExtendedKeyUsagePurpose::ClientAuth
        }];
        let cert = p
            .signed_by(&key, &self.cert, &self.key)
            .with_context(|| format!("signing {name}'s certificate"))?;
        Ok(Identity {
            cert_pem: cert.pem(),
            key_pem: key.serialize_pem(),
        })
    }
}

fn b64(pem: &str) -> String {
    base64::engine::general_purpose::STANDARD.encode(pem)
}

/// The router's `transport.link.tls` section: its certificate, the CA, client
/// certificates required.
pub fn listen_section(ca_pem: &str, router: &Identity) -> Value {
    json!({
        "root_ca_certificate_base64": b64(ca_pem),
        "listen_certificate_base64": b64(&router.cert_pem),
        "listen_private_key_base64": b64(&router.key_pem),
        "enable_mtls": true,
        "verify_name_on_connect": true,
    })
}

/// A client's `transport.link.tls` section: the CA it trusts the router with, its own
/// certificate.
pub fn connect_section(ca_pem: &str, me: &Identity) -> Value {
    json!({
        "root_ca_certificate_base64": b64(ca_pem),
        "connect_certificate_base64": b64(&me.cert_pem),
        "connect_private_key_base64": b64(&me.key_pem),
        "enable_mtls": true,
        "verify_name_on_connect": true,
    })
}

/// The host of a `tls/HOST:PORT` or `quic/HOST:PORT` endpoint.
pub fn endpoint_host(endpoint: &str) -> Option<String> {
    let rest = endpoint
        .strip_prefix("tls/")
        .or_else(|| endpoint.strip_prefix("quic/"))?;
    let rest = rest.split('#').next()?;
    let host = match rest.strip_prefix('[') {
        Some(v6) => v6.split(']').next()?,
        None => rest.rsplit_once(':')?.0,
    };
    (!host.is_empty()).then(|| host.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_host_of_a_tls_endpoint() {
        assert_eq!(
            endpoint_host("tls/127.0.0.1:7447").as_deref(),
            Some("127.0.0.1")
        );
        assert_eq!(
            endpoint_host("tls/robot-3.lan:7447").as_deref(),
            Some("robot-3.lan")
        );
        assert_eq!(endpoint_host("tls/[::1]:7447").as_deref(), Some("::1"));
        assert_eq!(
            endpoint_host("quic/robot-3.lan:7447").as_deref(),
            Some("robot-3.lan")
        );
        assert_eq!(endpoint_host("tcp/127.0.0.1:7447"), None);
    }

    #[test]
    fn a_ca_issues_server_and_client_certificates() {
        let ca = Authority::new("t").unwrap();
        let server = ca
            .issue("router", Some(&["127.0.0.1".to_string()]))
            .unwrap();
        let client = ca.issue("agent-0", None).unwrap();
        for pem in [&ca.cert_pem(), &server.cert_pem, &client.cert_pem] {
            assert!(pem.starts_with("-----BEGIN CERTIFICATE-----"), "{pem}");
        }
        assert!(client.key_pem.starts_with("-----BEGIN PRIVATE KEY-----"));
        assert_ne!(server.key_pem, client.key_pem);
    }
}
