/*---------------------------------------------------------------------------*\
  erosim: the immersed-boundary markers of one coupling window
\*---------------------------------------------------------------------------*/

#include "markerWindow.H"
#include "OSspecific.H"
#include "volMesh.H"
#include "UIPstream.H"
#include "UOPstream.H"

#include <algorithm>
#include <chrono>
#include <thread>
#include <fstream>
#include <iterator>

// * * * * * * * * * * * * * Private Member Functions  * * * * * * * * * * * //

void Foam::ibm::markerWindow::setMarkers(markersMessage& markers)
{
    X0_.transfer(markers.positions);
    Um_.transfer(markers.velocities);
    dVm_.transfer(markers.volumes);
    active_.transfer(markers.active);
    windowSteps_ = markers.windowSteps;
}


void Foam::ibm::markerWindow::scatterMarkers()
{
    Pstream::scatter(X0_);
    Pstream::scatter(Um_);
    Pstream::scatter(dVm_);
    Pstream::scatter(active_);
    Pstream::scatter(windowSteps_);
}


void Foam::ibm::markerWindow::shareStop(label& stop) const
{
    if (!Pstream::parRun())
    {
        return;
    }
    const int tag = UPstream::msgType();
    if (Pstream::master())
    {
        for (int proc = 1; proc < Pstream::nProcs(); ++proc)
        {
            UOPstream::write
            (
                UPstream::commsTypes::scheduled, proc,
                reinterpret_cast<const char*>(&stop), sizeof(label), tag
            );
        }
        return;
    }
    const label request = UPstream::nRequests();
    UIPstream::read
    (
        UPstream::commsTypes::nonBlocking, UPstream::masterNo(),
        reinterpret_cast<char*>(&stop), sizeof(label), tag
    );
    while (!UPstream::finishedRequest(request))
    {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    UPstream::resetRequests(request);
}


void Foam::ibm::markerWindow::addStep(const scalar dt)
{
    windowForce_ += stepForce_*dt;
    windowTime_ += dt;
    windowResidual_ = max(windowResidual_, stepResidual_);
    windowBaseDrag_ += stepBaseDrag_*dt;
    ++stepInWindow_;
}


void Foam::ibm::markerWindow::exchange(const bool withForces)
{
    const scalar t = mesh_.time().value();
    const scalar dt = mesh_.time().deltaTValue();
    label stop = 0;
    if (Pstream::master())
    {
        const double exchangeStart = stepTimers::now();
        if (withForces)
        {
            sendForces(false, t - dt);
        }
        markersMessage markers;
        if (receiver_->receive(link_(), markers))
        {
            setMarkers(markers);
        }
        else
        {
            stop = 1;
        }
        timers_.lap(stepTimers::exchange, exchangeStart);
        timers_.add(stepTimers::wait, link_->takeWaited());
    }
    const double scatterStart = stepTimers::now();
    shareStop(stop);
    if (stop)
    {
        Info<< name_ << ": STOP from the coupler; writing and ending after this step"
            << endl;
        mesh_.time().stopAt(Time::stopAtControls::saWriteNow);
        coupled_ = false;
    }
    else
    {
        scatterMarkers();
    }
    timers_.lap(stepTimers::scatter, scatterStart);
    windowStart_ = t - dt;
    stepInWindow_ = 0;
    windowForce_.setSize(X0_.size());
    windowForce_ = Zero;
    windowTime_ = 0;
    windowResidual_ = 0;
    windowBaseDrag_ = Zero;
}


void Foam::ibm::markerWindow::sendForces(const bool final, const scalar time)
{
    forcesMessage forces;
    vectorField mean(windowForce_/max(windowTime_, VSMALL));
    forces.steps = stepInWindow_;
    forces.lastWindow = final;
    forces.time = time;
    forces.windowDuration = windowTime_;
    forces.total = sum(mean);
    forces.residual = windowResidual_;
    forces.baseDrag = windowBaseDrag_/max(windowTime_, VSMALL);
    forces.forces.transfer(mean);
    link_->send(FORCES, forces.encode());
}


// * * * * * * * * * * * * * * * * Constructors  * * * * * * * * * * * * * * //

Foam::ibm::markerWindow::markerWindow(const word& name, const fvMesh& mesh)
:
    name_(name),
    mesh_(mesh),
    coupled_(false),
    windowStart_(0),
    windowSteps_(1),
    lastTimeIndex_(-1),
    stepInWindow_(0),
    windowTime_(0),
    stepResidual_(0),
    windowResidual_(0),
    stepBaseDrag_(Zero),
    windowBaseDrag_(Zero)
{}


Foam::ibm::markerWindow::~markerWindow()
{
    if (Pstream::master() && link_.valid() && coupled_)
    {
        // Close the last step; send its window if complete, then say goodbye
        if (stepForce_.size() == windowForce_.size() && lastTimeIndex_ >= 0)
        {
            addStep(mesh_.time().deltaTValue());
            if (stepInWindow_ >= windowSteps_)
            {
                sendForces(true, mesh_.time().value());
            }
        }
        link_->send(BYE, std::vector<char>());
    }
    else if (Pstream::master() && link_.valid())
    {
        link_->send(BYE, std::vector<char>());
    }
}


// * * * * * * * * * * * * * * * Member Functions  * * * * * * * * * * * * * //

void Foam::ibm::markerWindow::readMarkerFile(const fileName& markerFile)
{
    if (Pstream::master())
    {
        const fileName path(mesh_.time().globalPath()/markerFile);
        std::ifstream file(path.c_str(), std::ios::binary);
        if (!file)
        {
            FatalErrorInFunction
                << "cannot read markerFile " << path
                << " (write it with erosim case, or coupler.exchange.protocol.write_marker_file)"
                << exit(FatalError);
        }
        const std::vector<char> payload
        (
            (std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>()
        );
        try
        {
            markersMessage markers(markersMessage::decode(payload));
            setMarkers(markers);
        }
        catch (const payloadError& refused)
        {
            FatalErrorInFunction
                << "markerFile " << path << ": " << refused.what()
                << " (write it with erosim case, or "
                << "coupler.exchange.protocol.write_marker_file)"
                << exit(FatalError);
        }
    }
    scatterMarkers();
}


void Foam::ibm::markerWindow::connect(const dictionary& coupling)
{
    coupled_ = true;
    const label nCells = returnReduce(mesh_.nCells(), sumOp<label>());
    const scalar meshVolume = gSum(mesh_.V().field());
    const boundBox meshBox(mesh_.points(), true);
    const boundBox region(meshBox.min() - meshBox.span(), meshBox.max() + meshBox.span());
    if (Pstream::master())
    {
        link_ = couplerLink::New(coupling);
        receiver_.reset
        (
            new markersReceiver
            (
                label(std::min(int64_t(8)*nCells, int64_t(markersMessage::maxCount()))),
                "8 per cell of the " + std::to_string(nCells) + "-cell mesh",
                region,
                meshVolume
            )
        );
        receiver_->bound(link_());
        helloMessage hello;
        hello.role = helloMessage::roleFluid;
        hello.ranks = Pstream::nProcs();
        hello.time = mesh_.time().value();
        hello.name = std::string(name_);
        link_->send(HELLO, hello.encode());
        std::vector<char> reply;
        const uint32_t kind = link_->receive(reply);
        if (kind != HELLO)
        {
            link_->fail
            (
                std::string("expected HELLO from the coupler, received ") + kindName(kind)
            );
        }
        link_->takeWaited();  // the steps' record times the exchanges of windows only
    }
}


void Foam::ibm::markerWindow::openForceFile()
{
    if (Pstream::master())
    {
        const fileName dir(mesh_.time().globalPath()/"postProcessing"/name_);
        mkDir(dir);
        // A continued run (start time > 0) starts its own file, so that what the earlier run
        // wrote is kept: forces_<startTime>.dat (coupler.foam.read_ibm_forces joins them).
        const Time& runTime = mesh_.time();
        const word file
        (
            runTime.value() > 0
          ? word("forces_" + runTime.timeName() + ".dat")
          : word("forces.dat")
        );
        forceFile_.reset(new OFstream(dir/file));
        forceFile_()
            << "# time  Fx Fy Fz (force of the fluid on the body, per unit density)"
            << "  residual max|U_l - U_target|  active_markers"
            << "  clock_s (master's wall clock at this call)  predictor_s stencil_s"
            << " iterations_s source_s exchange_s wait_s scatter_s (master's wall"
            << " seconds since the previous line)  base_Fx base_Fy base_Fz (drag of the"
            << " fluid on the baseWalls at the step's start, per unit density)" << endl;
    }
}


void Foam::ibm::markerWindow::beginStep()
{
    const label timeIndex = mesh_.time().timeIndex();
    if (timeIndex != lastTimeIndex_)  // else another outer corrector of the same step
    {
        if (lastTimeIndex_ >= 0 && stepForce_.size() == windowForce_.size())
        {
            addStep(mesh_.time().deltaT0Value());
        }
        if (coupled_ && (lastTimeIndex_ < 0 || stepInWindow_ >= windowSteps_))
        {
            exchange(lastTimeIndex_ >= 0);
        }
        else if (lastTimeIndex_ < 0)
        {
            windowStart_ = mesh_.time().value() - mesh_.time().deltaTValue();
            windowForce_.setSize(X0_.size(), Zero);
        }
        lastTimeIndex_ = timeIndex;
    }
    stepForce_.setSize(X0_.size());
    stepForce_ = Zero;
    stepResidual_ = 0;
    stepBaseDrag_ = Zero;
}


Foam::tmp<Foam::vectorField> Foam::ibm::markerWindow::positions() const
{
    const scalar t = mesh_.time().value();
    return tmp<vectorField>(new vectorField(X0_ + Um_*(t - windowStart_)));
}


Foam::vector Foam::ibm::markerWindow::recordStep
(
    const vectorField& force,
    const scalar residual,
    const label nActive,
    const vector& baseDrag
)
{
    stepForce_ = force;
    stepResidual_ = residual;
    stepBaseDrag_ = baseDrag;
    const vector total(sum(stepForce_));
    if (Pstream::master())
    {
        OFstream& os = forceFile_();
        os  << mesh_.time().value() << tab << total.x() << tab << total.y() << tab
            << total.z() << tab << stepResidual_ << tab << nActive;
        // the clock to the microsecond over a long run; the parts to 6 digits
        const int digits = os.precision(15);
        os  << tab << timers_.callClock();
        os.precision(digits);
        for (label p = 0; p < stepTimers::nParts; ++p)
        {
            os  << tab << timers_[stepTimers::part(p)];
        }
        os  << tab << baseDrag.x() << tab << baseDrag.y() << tab << baseDrag.z() << endl;
    }
    timers_.clear();
    if (Pstream::master() && !link_.valid() && mesh_.time().writeTime())
    {
        // every marker's force of this step (every rank holds them all), for markers from
        // a file: a coupled fluid sends them to the coupler every window instead
        const Time& runTime = mesh_.time();
        OFstream file
        (
            runTime.globalPath()/"postProcessing"/name_
           /word("markerForces_" + runTime.timeName() + ".dat")
        );
        file.precision(12);
        file<< "# x y z  Fx Fy Fz (force of the fluid on the marker, per unit density)"
            << "  active" << nl;
        const vectorField X(positions());
        forAll(X, l)
        {
            file<< X[l].x() << tab << X[l].y() << tab << X[l].z() << tab
                << force[l].x() << tab << force[l].y() << tab << force[l].z() << tab
                << active_[l] << nl;
        }
    }
    return total;
}


Foam::label Foam::ibm::markerWindow::nActive() const
{
    label n = 0;
    forAll(active_, l) { n += (active_[l] != 0); }
    return n;
}


// ************************************************************************* //
