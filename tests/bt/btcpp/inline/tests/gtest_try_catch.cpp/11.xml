    <root BTCPP_format="4">
       <BehaviorTree>
          <TryCatch>
            <AlwaysRunning/>
            <CountCatch/>  <!-- catch -->
          </TryCatch>
       </BehaviorTree>
    </root>
