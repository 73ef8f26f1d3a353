/*---------------------------------------------------------------------------*\
  erosim: ibmExchangeEcho

Description
    The fluid's end of the exchange protocol without the fluid: connects like the
    immersedBoundaryForce option (HELLO), then answers every MARKERS frame with a
    FORCES frame of the same size, until STOP. Used by benchmarks/bench_ibm.py to
    time the exchange round trip of the project's two real implementations
    (couplerLink.C and couplerMessages.C here, coupler/exchange/transport.py
    and protocol.py there) without a flow solve, and by benchmarks/fuzz_exchange.py
    to fuzz the option's receive: the frames, payloads and the receive of MARKERS
    or STOP (markersReceiver, with its bound on the markers) are those of the
    option itself. A refused frame ends it like the option: ERROR to the coupler,
    then a FatalError naming the frame (exit code 1).

Usage
    ibmExchangeEcho <socket path> | -file <directory> [-maxMarkers N] [-timeout S]

    -maxMarkers N   the most markers the first window may bring (default: what
                    the protocol's largest payload holds)
    -timeout S      seconds to wait for the coupler (default 60)
\*---------------------------------------------------------------------------*/

#include "couplerLink.H"
#include "couplerMessages.H"
#include "dictionary.H"
#include "IOstreams.H"

#include <cstdlib>
#include <string>

using namespace Foam;

int main(int argc, char* argv[])
{
    const char* usage =
        "usage: ibmExchangeEcho <socket path> | -file <directory>"
        " [-maxMarkers N] [-timeout S]";
    dictionary dict;
    label maxMarkers = ibm::markersMessage::maxCount();
    scalar timeout = 60.0;
    bool haveAddress = false;
    for (int i = 1; i < argc; ++i)
    {
        const std::string arg(argv[i]);
        const bool hasValue = (i + 1 < argc);
        if (arg == "-file" && hasValue)
        {
            dict.set("transport", word("file"));
            dict.set("directory", fileName(argv[++i]));
            haveAddress = true;
        }
        else if (arg == "-maxMarkers" && hasValue)
        {
            maxMarkers = label(std::atol(argv[++i]));
        }
        else if (arg == "-timeout" && hasValue)
        {
            timeout = std::atof(argv[++i]);
        }
        else if (arg[0] != '-' && !haveAddress)
        {
            dict.set("transport", word("socket"));
            dict.set("address", fileName(arg));
            haveAddress = true;
        }
        else
        {
            Info<< usage << endl;
            return 1;
        }
    }
    if (!haveAddress || maxMarkers < 0 || !(timeout > 0))
    {
        Info<< usage << endl;
        return 1;
    }
    dict.set("timeout", timeout);
    autoPtr<ibm::couplerLink> link(ibm::couplerLink::New(dict));
    ibm::markersReceiver receiver
    (
        maxMarkers,
        "the ibmExchangeEcho -maxMarkers bound"
    );
    receiver.bound(link());

    ibm::helloMessage hello;
    hello.role = ibm::helloMessage::roleFluid;
    hello.ranks = 1;
    hello.time = 0.0;
    hello.name = "ibmExchangeEcho";
    link->send(ibm::HELLO, hello.encode());
    std::vector<char> payload;
    const uint32_t kind = link->receive(payload);
    if (kind != ibm::HELLO)
    {
        link->fail
        (
            std::string("expected HELLO from the coupler, received ") + ibm::kindName(kind)
        );
    }

    label windows = 0;
    ibm::markersMessage markers;
    while (receiver.receive(link(), markers))
    {
        // Echo the velocities as forces
        ibm::forcesMessage forces;
        forces.steps = markers.windowSteps;
        forces.lastWindow = false;
        forces.time = markers.time;
        forces.windowDuration = 0.0;
        forces.total = sum(markers.velocities);
        forces.residual = 0.0;
        forces.baseDrag = Zero;
        forces.forces.transfer(markers.velocities);
        link->send(ibm::FORCES, forces.encode());
        ++windows;
    }
    link->send(ibm::BYE, std::vector<char>());
    Info<< "ibmExchangeEcho: " << windows << " windows" << endl;
    return 0;
}
