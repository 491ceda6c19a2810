# ingress-nginx in front of the workers. Cookie affinity: the first response sets
# `lagrangelab-route`, and every later request of that browser — the REST calls of its
# sessions, the viewer's page and its websocket — reaches the same pod, which owns the
# sessions. If the pod goes away the controller picks another and resets the cookie; the
# page rebuilds its session there ("the simulation restarted").
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: lagrangelab
  namespace: lagrangelab
  annotations:
    nginx.ingress.kubernetes.io/affinity: cookie
    nginx.ingress.kubernetes.io/affinity-mode: persistent  # never moved by a scale-up
    nginx.ingress.kubernetes.io/session-cookie-name: lagrangelab-route
    nginx.ingress.kubernetes.io/session-cookie-path: /
    nginx.ingress.kubernetes.io/session-cookie-max-age: "43200"  # a lab day, 12 h
    nginx.ingress.kubernetes.io/session-cookie-samesite: Lax
    nginx.ingress.kubernetes.io/session-cookie-secure: "true"
    nginx.ingress.kubernetes.io/session-cookie-change-on-failure: "true"
    # websockets (the viewer, the state stream) stay open for a lesson: no idle cut at 60 s
    nginx.ingress.kubernetes.io/proxy-read-timeout: "3600"
    nginx.ingress.kubernetes.io/proxy-send-timeout: "3600"
    nginx.ingress.kubernetes.io/proxy-connect-timeout: "5"
    nginx.ingress.kubernetes.io/proxy-body-size: 1m  # the app refuses more than 64 KB itself
    nginx.ingress.kubernetes.io/ssl-redirect: "true"
    # cert-manager.io/cluster-issuer: letsencrypt  # if cert-manager makes the certificate
spec:
  ingressClassName: nginx
  tls:
    - hosts:
        - lab.example.edu
      secretName: lagrangelab-tls
  rules:
    - host: lab.example.edu
      http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service:
                name: lagrangelab
                port:
                  name: http
